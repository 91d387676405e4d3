"""The repository's folders, for tests in any test/ subfolder (no ROS import)."""

import os

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_PARAMS = os.path.join(REPO_ROOT, 'config', 'planner_params_default.yaml')
WORLDS_DIR = os.path.join(REPO_ROOT, 'worlds')
