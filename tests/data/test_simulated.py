"""The simulator's scenarios: one per flow regime, on the road layouts the cross-location experiment uses."""

import pytest

from swift_pyg.data import DATASETS, ROAD_LAYOUTS, regime_scenarios, sumo_regime_scenarios
from swift_pyg.data.simulated import REGIME_DEMAND


def test_the_default_layout_is_todays_traffic():
    scenarios = regime_scenarios(minutes=2.0, seed=5)
    assert list(scenarios) == ["free", "synchronized", "congested"]
    assert [s.seed for s in scenarios.values()] == [5, 6, 7] and all(s.minutes == 2.0 for s in scenarios.values())
    assert all(s.road.on_ramp is not None for s in scenarios.values())
    assert [s.road.lane_drop is not None for s in scenarios.values()] == [False, False, True]
    assert [(s.demand, s.road.on_ramp.demand) for s in scenarios.values()] == list(REGIME_DEMAND.values())


@pytest.mark.parametrize("layout", sorted(ROAD_LAYOUTS))
def test_every_layout_carries_the_same_flow(layout):
    for regime, s in regime_scenarios(layout=layout).items():
        ramp = s.road.on_ramp.demand if s.road.on_ramp is not None else 0.0
        assert s.demand + ramp == sum(REGIME_DEMAND[regime])
        assert (s.road.on_ramp is not None) == ("ramp" in ROAD_LAYOUTS[layout][regime])
        assert (s.road.lane_drop is not None) == ("drop" in ROAD_LAYOUTS[layout][regime])
    for regime, s in sumo_regime_scenarios(layout=layout).items():
        assert s.demand + s.ramp_demand == sum(REGIME_DEMAND[regime])
        assert (s.lane_drop is not None) == ("drop" in ROAD_LAYOUTS[layout][regime])


def test_the_layout_is_a_dataset_option_and_unknown_ones_are_named():
    assert "layout" in DATASETS["sim"].options and "layout" in DATASETS["sumo"].options
    with pytest.raises(ValueError, match="unknown road layout 'roundabout'"):
        regime_scenarios(layout="roundabout")
