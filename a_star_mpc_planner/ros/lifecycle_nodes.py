"""
Managed (lifecycle) versions of mpc_node and a_star_node, as Nav2 brings its servers up.

The executables ``mpc_lifecycle_node`` and ``a_star_lifecycle_node`` start the same node
logic as ``mpc_node`` and ``a_star_node`` (the :class:`MPCNodeCore` and
:class:`AStarNodeCore` mixins), under the same node names and parameters, as
``rclpy.lifecycle`` nodes that wait, unconfigured, for their transitions
(``ros2 lifecycle set /mpc_node configure``, then ``activate``; or
``full_stack.launch.py managed:=true``):

- configure: builds the controllers' solvers (mpc_node) or the A* kernels (a_star_node), and
  mpc_node's publishers and subscriptions;
- activate: starts the control loop (replanning) and the publishing; the log says "ready";
- deactivate: mpc_node sends one zero command; both stop acting;
- cleanup: mpc_node destroys what configure made (a_star_node keeps its inputs, so a goal
  sent meanwhile is kept); shutdown: deactivates first.
"""

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .a_star_node import AStarNodeCore
from .mpc_node import MPCNodeCore
from .node_main import run_node

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE


class _Managed:
    """The transitions, mapped onto a core's configure/activate/deactivate/cleanup."""

    def _transition(self, name: str, step) -> TransitionCallbackReturn:
        try:
            step()
        except Exception as exc:        # a solver that does not build: stay where we are
            self.get_logger().error(f'{name} failed: {type(exc).__name__}: {exc}')
            return FAILURE
        return SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Build what the node needs to act (solvers, kernels)."""
        return self._transition('configure', self.configure_node)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start acting and publishing."""
        return self._transition('activate', self.activate_node)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop (mpc_node: one zero command first)."""
        return self._transition('deactivate', self.deactivate_node)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Back to unconfigured."""
        return self._transition('cleanup', self.cleanup_node)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Finalize from any primary state: stop first."""
        return self._transition('shutdown', self.deactivate_node)


class MPCLifecycleNode(_Managed, MPCNodeCore, LifecycleNode):
    """mpc_node, managed: unconfigured until ``configure``, silent until ``activate``."""

    def __init__(self, **kwargs):
        super().__init__('mpc_node', **kwargs)
        self._declare()
        self.get_logger().info('mpc_node (managed) unconfigured: waiting for configure')


class AStarLifecycleNode(_Managed, AStarNodeCore, LifecycleNode):
    """a_star_node, managed: takes goals at once, plans and publishes once active."""

    def __init__(self, **kwargs):
        super().__init__('a_star_node', **kwargs)
        self._declare()
        self.get_logger().info('a_star_node (managed) unconfigured: waiting for configure')

    def cleanup_node(self):
        """Nothing to undo: the kernels stay compiled, the inputs are kept."""


def mpc_main(args=None):
    """Run the managed mpc_node until Ctrl-C or SIGTERM (a zero command when active)."""
    run_node('mpc_node', MPCLifecycleNode, args)


def a_star_main(args=None):
    """Run the managed a_star_node until Ctrl-C or SIGTERM."""
    run_node('a_star_node', AStarLifecycleNode, args)
