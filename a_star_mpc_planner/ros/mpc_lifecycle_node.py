"""mpc_lifecycle_node: the managed mpc_node (see :mod:`.lifecycle_nodes`)."""

from .lifecycle_nodes import mpc_main as main

__all__ = ['main']

if __name__ == '__main__':
    main()
