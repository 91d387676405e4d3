"""The MPC controllers by mode: built once, configs queued and applied on the cycle thread."""

from dataclasses import replace
import math

from a_star_mpc_planner.control.controller_bank import ControllerBank
from a_star_mpc_planner.control.mpc.mpcc import MPCCConfig
from a_star_mpc_planner.control.mpc.tracking import MPCConfig


class FakeController:
    STRUCTURAL_FIELDS = ('N', 'dt')

    def __init__(self, config):
        self.config, self.updates = config, []

    def update_config(self, config):
        self.config = config
        self.updates.append(config)


def bank():
    built = []

    def make(config):
        built.append(FakeController(config))
        return built[-1]
    return ControllerBank({'contouring': make, 'tracking': make},
                          {'contouring': MPCCConfig(), 'tracking': MPCConfig()}), built


def test_a_controller_is_built_on_first_use_and_kept():
    b, built = bank()
    assert b.built_controller('tracking') is None
    first = b.get('tracking')
    assert b.get('tracking') is first and len(built) == 1
    assert b.built_controller('tracking') is first and b.built_controller('contouring') is None


def test_queued_configs_apply_on_the_next_get_and_name_structural_changes():
    b, _ = bank()
    controller = b.get('contouring')
    b.set_config('contouring', replace(MPCCConfig(), N=30, w_contour=5.0))
    assert b.config('contouring').N == 30 and controller.config.N == 50   # queued only
    assert b.pending_rebuilds() == ['N']
    assert b.apply_pending() == ['N']
    assert controller.config.N == 30 and controller.updates and b.pending_rebuilds() == []


def test_only_a_structural_change_counts_as_a_rebuild_and_is_timed():
    b, _ = bank()
    b.get('contouring')
    b.set_config('contouring', replace(MPCCConfig(), w_contour=5.0))    # a weight: no rebuild
    assert b.apply_pending() == [] and b.rebuilds == 0 and math.isnan(b.rebuild_s)
    b.set_config('contouring', replace(MPCCConfig(), dt=0.05))
    assert b.apply_pending() == ['dt'] and b.rebuilds == 1 and b.rebuild_s >= 0.0


def test_the_tracking_cruise_speed_is_capped_at_vx_max_in_force():
    b, _ = bank()
    config = replace(MPCConfig(), v_ref=0.4, vx_max=0.25)
    b.set_config('tracking', config)
    controller = b.get('tracking')
    assert controller.config.v_ref == 0.25 and b.config('tracking').v_ref == 0.4
    assert config.cruise_speed() == 0.25 and MPCCConfig().cruise_speed() is None
    assert MPCCConfig().in_force() == MPCCConfig()
