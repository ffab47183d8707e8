"""Named schemes (tmps/schemes.py): a scene's model is a scheme chosen by name, never loose switches."""

import json
from pathlib import Path

import pytest

from tmps import schemes
from tmps.cli import main
from tmps.params import COMMON, SURFACE_TENSION, ParameterError, common, resolve, with_surface_tension
from tmps.scene import load_module, resolve_values

SCENES = sorted((Path(__file__).resolve().parents[1] / "scenes").glob("*.py"))


@pytest.mark.parametrize("scheme", list(schemes.SCHEMES))
def test_every_scheme_sets_every_switch_to_a_value_its_parameter_accepts(scheme):
    spec = {**COMMON, **SURFACE_TENSION}
    for name, value in schemes.get(scheme).switches.items():
        assert name in spec, f"{scheme}: switch {name} is no parameter"
        assert spec[name].coerce(name, value) == value


def test_experimental_parameters_are_parameters_no_scheme_sets():
    assert set(schemes.EXPERIMENTAL) <= set(COMMON)
    assert not set(schemes.EXPERIMENTAL) & set(schemes.SWITCHES)


def test_a_scheme_missing_a_switch_is_refused():
    with pytest.raises(ValueError, match="missing"):
        schemes.Scheme("broken", "", {"weight": "classic"})


def test_a_scene_that_sets_a_switch_is_refused():
    with pytest.raises(KeyError, match="scheme switch"):
        common(gradient="pmin")
    with pytest.raises(KeyError, match="scheme switch"):
        with_surface_tension(common(), st_model="chord")


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_scene_and_preset_runs_its_schemes_switches_unchanged(path):
    """No scene or preset sets a switch: each resolves to exactly its scheme's bundle."""
    mod = load_module(path)
    for preset in [None, *getattr(mod, "PRESETS", {})]:
        values = resolve_values(mod, preset)
        assert schemes.describe(values)["overridden"] == {}, (path.stem, preset)


def test_scheme_layers_resolve_in_order_and_a_set_switch_is_recorded_as_overridden():
    spec = with_surface_tension(common(scheme="paper2004"))
    assert resolve(spec)["gradient"] == "pmin"
    v = resolve(spec, {"scheme": "classic"})
    assert (v["gradient"], v["st_model"]) == ("sum", "csf")
    v = resolve(spec, {"scheme": "classic"}, {"gradient": "pmin"})
    assert schemes.describe(v) == {"name": "classic", "switches": {s: v[s] for s in schemes.SWITCHES},
                                   "overridden": {"gradient": ["sum", "pmin"]}}
    with pytest.raises(ParameterError, match="scheme"):
        resolve(spec, {"scheme": "nonesuch"})


@pytest.mark.slow
def test_run_scheme_flag_is_recorded_in_the_manifest(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "scenes/hydrostatic.py", "--scheme", "smooth", "--set", "collision=false", "--t-end", "0.002",
               "--out", str(out), "--quiet", "--no-render", "--checkpoint-every", "0"])
    assert rc == 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["scheme"]["name"] == "smooth"
    assert man["scheme"]["switches"]["weight"] == "paper"
    assert man["scheme"]["overridden"] == {"collision": [True, False]}
    assert main(["run", "scenes/hydrostatic.py", "--scheme", "nonesuch", "--out", str(tmp_path / "x")]) == 2
    assert "scheme" in capsys.readouterr().err
