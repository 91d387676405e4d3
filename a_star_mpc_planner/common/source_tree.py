"""Where the source tree is: the repository root, which is the ROS package."""

import os

# The repository root: three levels above this file.
SOURCE_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def source_path(*parts: str) -> str:
    """Return a file or folder of the source tree (the repository root is the package)."""
    return os.path.join(SOURCE_ROOT, *parts)
