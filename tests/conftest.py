"""Shared fixtures."""

import pytest

from granratchet_md.spec import load_spec


@pytest.fixture
def triangle_spec():
    return load_spec("triangle")


def small_dict(**overrides):
    """A small valid spec dict; ``overrides`` maps 'section.key' to a value (None deletes)."""
    data = {
        "gas": {"n_disks": 100, "diameter": 1.0, "mass": 1.0, "restitution": 0.9, "box": [60.0, 60.0]},
        "bath": {"temperature": 1.0, "relaxation_time": 50.0},
        "object": {"shape": "triangle", "side": 5.0, "mass": 10.0,
                   "restitution_left": 1.0, "restitution_right": 0.5},
        "run": {"duration": 100.0, "equilibration": 10.0, "sample_interval": 1.0, "seed": 3},
    }
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if not name:
            if value is None:
                data.pop(section, None)
            else:
                data[section] = value
        elif value is None:
            data[section].pop(name, None)
        else:
            data.setdefault(section, {})[name] = value
    return data
