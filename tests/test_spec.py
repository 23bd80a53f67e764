"""Input schema: canonical forms, hashing, replace, and every rejection class."""

import math

import pytest

from granratchet_md.spec import MAX_PACKING_FRACTION, Spec, SpecError, load_spec, preset_names

from .conftest import small_dict


def test_presets_load_and_include_the_required_bodies():
    names = preset_names()
    assert {"triangle", "piston", "motor"} <= set(names)
    shapes = {load_spec(n).object.shape for n in names if load_spec(n).object is not None}
    assert {"triangle", "piston", "isosceles"} <= shapes


@pytest.mark.parametrize("name", preset_names())
def test_round_trip_through_toml_and_dict(name):
    spec = load_spec(name)
    assert Spec.from_toml(spec.to_toml()) == spec
    assert Spec.from_dict(spec.to_dict()) == spec
    assert Spec.from_toml(spec.to_toml()).spec_hash == spec.spec_hash


def test_exclusive_alternatives_resolve_to_one_canonical_form():
    by_ratio = Spec.from_dict(small_dict(**{"object.mass": None, "object.mass_ratio": 0.1}))
    by_mass = Spec.from_dict(small_dict())
    assert by_ratio.object.mass == pytest.approx(10.0)
    assert by_ratio.spec_hash == by_mass.spec_hash
    phi = 100 * math.pi / 4 / 3600.0
    by_phi = Spec.from_dict(small_dict(**{"gas.box": None, "gas.packing_fraction": phi}))
    assert by_phi.gas.box == pytest.approx((60.0, 60.0))
    assert by_phi.spec_hash == by_mass.spec_hash
    assert by_phi.gas.packing_fraction == pytest.approx(phi)


def test_bath_inf_switches_the_bath_off():
    for value in ("inf", math.inf):
        spec = Spec.from_dict(small_dict(**{"bath.relaxation_time": value}))
        assert not spec.bath.enabled and spec.bath.gamma == 0.0
        assert 'relaxation_time = "inf"' in spec.to_toml()
        assert Spec.from_toml(spec.to_toml()) == spec


def test_gas_only_spec():
    spec = Spec.from_dict(small_dict(object=None))
    assert spec.object is None and spec.mass_ratio is None
    assert "[object]" not in spec.to_toml()


def test_replace_for_sweeps():
    spec = Spec.from_dict(small_dict())
    assert spec.replace("object.restitution_right", 0.3).object.restitution_right == 0.3
    light = spec.replace("object.mass_ratio", 10.0)  # drops the exclusive 'mass'
    assert light.object.mass == pytest.approx(0.1)
    both = spec.replace({"gas.n_disks": 50, "object.restitution_left": 0.8})
    assert (both.gas.n_disks, both.object.restitution_left) == (50, 0.8)
    assert spec.object.restitution_right == 0.5  # frozen original untouched
    with pytest.raises(SpecError, match="object.restitution_right"):
        spec.replace("object.restitution_right", 1.5)
    with pytest.raises(SpecError, match="object.restitution_rigth"):
        spec.replace("object.restitution_rigth", 0.5)


def test_hash_is_stable_and_sensitive():
    spec = Spec.from_dict(small_dict())
    assert spec.spec_hash == Spec.from_dict(small_dict()).spec_hash
    assert spec.spec_hash != spec.replace("run.seed", 4).spec_hash
    assert len(spec.spec_hash) == 64


BAD = [
    # (overrides, field named in the message, what it tests)
    ({"gass": {"n_disks": 1}}, "gass", "unknown section"),
    ({"gas.n_disk": 10}, "gas.n_disk", "unknown key"),
    ({"object.restitution_rigth": 0.5}, "object.restitution_rigth", "unknown key"),
    ({"gas.n_disks": "100"}, "gas.n_disks", "wrong type"),
    ({"gas.n_disks": 10.0}, "gas.n_disks", "float for an integer"),
    ({"gas.restitution": True}, "gas.restitution", "bool for a number"),
    ({"gas.diameter": math.nan}, "gas.diameter", "NaN"),
    ({"gas.mass": math.inf}, "gas.mass", "inf where finite is needed"),
    ({"gas.n_disks": 0}, "gas.n_disks", "non-positive count"),
    ({"gas.diameter": -1.0}, "gas.diameter", "non-positive size"),
    ({"object.mass": 0.0}, "object.mass", "non-positive mass"),
    ({"run.duration": 0.0}, "run.duration", "non-positive duration"),
    ({"run.equilibration": -1.0}, "run.equilibration", "negative duration"),
    ({"gas.restitution": 1.1}, "gas.restitution", "restitution > 1"),
    ({"object.restitution_left": -0.1}, "object.restitution_left", "restitution < 0"),
    ({"gas.packing_fraction": 0.1}, "gas.box", "both exclusive fields"),
    ({"gas.box": None}, "gas.box", "neither exclusive field"),
    ({"object.mass_ratio": 0.1}, "object.mass", "both mass and mass_ratio"),
    ({"object.mass": None}, "object.mass", "neither mass nor mass_ratio"),
    ({"object.shape": "square"}, "object.shape", "unknown shape"),
    ({"object.apex_angle": 30.0}, "object.apex_angle", "key not for this shape"),
    ({"object.side": None}, "object.side", "missing shape key"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]},
     "object.vertices", "non-convex polygon"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[1, 1], [1, 1], [1, 1]]},
     "object.vertices", "fewer than 2 distinct vertices"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [3, 3], [3, 0], [0, 3]]},
     "object.vertices", "self-intersecting bow-tie"),
    ({"object.shape": "polygon", "object.side": None,
      "object.vertices": [[0.0, 2.0], [-1.18, -1.62], [1.9, 0.62], [-1.9, 0.62], [1.18, -1.62]]},
     "object.vertices", "five-pointed star: every turn convex, wound twice"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [2, 0]]},
     "object.vertices", "two vertices: a segment is a piston"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [1, 1], [3, 3]]},
     "object.vertices", "collinear vertices: zero area"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [3, 0], [3, 3], [3, 0], [0, 3]]},
     "object.vertices", "repeated vertex"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [3, 0], [3, 3], [0, 0]]},
     "object.vertices", "closing vertex repeated"),
    ({"object.shape": "polygon", "object.side": None, "object.vertices": [[0, 0], [1]]},
     "object.vertices", "malformed vertices"),
    ({"object.side": 59.5}, "object", "object does not fit in the box"),
    ({"gas.n_disks": 4000}, "gas.n_disks", "packing fraction unreachable with the object"),
    ({"gas.box": None, "gas.packing_fraction": MAX_PACKING_FRACTION}, "gas.packing_fraction", "unreachable phi"),
    ({"gas.box": [60.0]}, "gas.box", "box not a pair"),
    ({"bath.relaxation_time": "never"}, "bath.relaxation_time", "bad string"),
    ({"run.sample_interval": 1000.0}, "run.sample_interval", "sample interval beyond duration"),
    ({"run.seed": -1}, "run.seed", "negative seed"),
    ({"edmd": {"check_overlap": "yes"}}, "edmd.check_overlap", "bool field"),
    ({"dsmc": {"enskogg": True}}, "dsmc.enskogg", "unknown engine knob"),
]


@pytest.mark.parametrize("overrides,field,what", BAD, ids=[b[2] for b in BAD])
def test_rejections_name_the_field(overrides, field, what):
    with pytest.raises(SpecError) as info:
        Spec.from_dict(small_dict(**overrides))
    assert info.value.field == field, (what, str(info.value))
    assert str(info.value).startswith(field)


def test_unknown_key_suggests_the_nearest_valid_name():
    with pytest.raises(SpecError, match="did you mean 'restitution_right'"):
        Spec.from_dict(small_dict(**{"object.restitution_rigth": 0.5}))


def test_polygon_in_any_orientation_and_isosceles():
    square = [[0, 0], [0, 3], [3, 3], [3, 0]]  # clockwise
    spec = Spec.from_dict(small_dict(**{"object.shape": "polygon", "object.side": None, "object.vertices": square}))
    assert spec.object.vertices[0] == (0.0, 0.0)
    iso = Spec.from_dict(small_dict(**{"object.shape": "isosceles", "object.apex_angle": 40.0}))
    assert iso.object.apex_angle == 40.0


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gas\nn_disks = 3")
    with pytest.raises(SpecError, match="not valid TOML"):
        load_spec(bad)
    with pytest.raises(SpecError, match="cannot read"):
        load_spec(tmp_path / "missing.toml")
    with pytest.raises(SpecError, match="no preset"):
        load_spec("no-such-preset")


@pytest.mark.parametrize("vertices,reason", [
    ([[0, 0], [3, 3], [3, 0], [0, 3]], "intersects itself"),
    ([[0.0, 2.0], [-1.18, -1.62], [1.9, 0.62], [-1.9, 0.62], [1.18, -1.62]], "intersects itself"),
    ([[0, 0], [2, 0]], "at least 3 vertices"),
    ([[0, 0], [1, 1], [3, 3]], "zero area"),
    ([[0, 0], [3, 0], [3, 3], [3, 0], [0, 3]], "coincide"),
    ([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], "not convex at vertex 2"),
])
def test_bodies_that_cannot_exist_say_why(vertices, reason):
    with pytest.raises(SpecError, match=reason) as info:
        Spec.from_dict(small_dict(**{"object.shape": "polygon", "object.side": None, "object.vertices": vertices}))
    assert info.value.field == "object.vertices"


def test_redundant_vertex_on_an_edge_is_dropped():
    spec = Spec.from_dict(small_dict(**{"object.shape": "polygon", "object.side": None,
                                        "object.vertices": [[0, 0], [1.5, 0], [3, 0], [3, 3], [0, 3]]}))
    from granratchet_md.geometry import Body

    assert Body.from_spec(spec).n_vertices == 4


def test_a_retired_key_loads_off_and_is_refused_on():
    """Stored sweeps written before [edmd] decorrelate retired still load (false: the same spec
    as without it); true names its replacement."""
    base = {"gas": {"n_disks": 10, "box": [20.0, 20.0]}}
    assert load_spec({**base, "edmd": {"decorrelate": False}}) == load_spec(base)
    with pytest.raises(SpecError, match="molecular_chaos"):
        load_spec({**base, "edmd": {"decorrelate": True}})
