"""a_star_lifecycle_node: the managed a_star_node (see :mod:`.lifecycle_nodes`)."""

from .lifecycle_nodes import a_star_main as main

__all__ = ['main']

if __name__ == '__main__':
    main()
