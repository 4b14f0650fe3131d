"""Every setting of the package's transforms is in its repr: a dataset's cache is keyed by its pre-transform's
repr, so a setting left out would reuse a stale cache. Each transform class of the package is listed here (a new
one fails until it is), and changing any one of its constructor's arguments changes the repr."""

import inspect

import pytest
from torch_geometric.transforms import BaseTransform

import swift_pyg.data  # noqa: F401 - the transforms' modules, so that their classes are subclasses here
import swift_pyg.flow  # noqa: F401
import swift_pyg.smallworld  # noqa: F401
from swift_pyg.data import AgentFrame, NoisyHistory
from swift_pyg.flow import FlowRegimeLabel, OptimalVelocityModel
from swift_pyg.smallworld import SmallWorldGraph, SmallWorldSpec

#: class -> (the arguments of a base instance, another value for every constructor argument)
OTHER_VALUES = {
    AgentFrame: ({}, {"agent": 0, "default_heading": 1.0}),
    NoisyHistory: ({"rho": 1.0}, {"rho": 2.0, "unit": 0.2, "seed": 1}),
    FlowRegimeLabel: ({}, {"model": OptimalVelocityModel.highway(), "lane_width": 3.0}),
    SmallWorldGraph: ({}, {"spec": SmallWorldSpec(alpha=0.7), "seed": 1, "fields": {"varphi": 2.0}}),
}


def package_transforms() -> set:
    found, todo = set(), [BaseTransform]
    while todo:
        for sub in todo.pop().__subclasses__():
            todo.append(sub)
            if sub.__module__.startswith("swift_pyg."):
                found.add(sub)
    return found


def test_every_transform_of_the_package_is_listed():
    assert package_transforms() == set(OTHER_VALUES)


@pytest.mark.reliability("stale caches", "handled")
@pytest.mark.parametrize("cls", list(OTHER_VALUES), ids=lambda c: c.__name__)
def test_every_constructor_argument_is_in_the_repr(cls):
    base, other = OTHER_VALUES[cls]
    parameters = [p for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"]
    assert {p.name for p in parameters} == set(other), "a value for every argument"
    for p in parameters:
        changed = dict(base)
        if p.kind is p.VAR_KEYWORD:
            changed.update(other[p.name])
        else:
            changed[p.name] = other[p.name]
        assert repr(cls(**changed)) != repr(cls(**base)), f"{cls.__name__}({p.name}=...) leaves the repr unchanged"
