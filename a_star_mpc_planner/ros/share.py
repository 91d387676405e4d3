"""The files the package ships (config, worlds): in its installed share, else the source tree."""

import os

from ament_index_python.packages import get_package_share_directory

from ..common.source_tree import source_path

PACKAGE = 'a_star_mpc_planner'


def package_path(*parts: str) -> str:
    """Return a file or folder the package ships: in its installed share, else the source tree."""
    try:
        path = os.path.join(get_package_share_directory(PACKAGE), *parts)
        if os.path.exists(path):
            return path
    except Exception:   # PackageNotFoundError, or AMENT_PREFIX_PATH unset
        pass
    return source_path(*parts)


def worlds_dir() -> str:
    """Return the built-in worlds' directory (installed share, else the source tree)."""
    return package_path('worlds')
