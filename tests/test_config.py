"""The typed params: params.yaml is the dataclass defaults key for key; bad keys and values are named."""

import dataclasses

import pytest
import yaml

from autograsp.config import DiffParams, Params, ParamsError, QAParams, load_params, to_dict
from conftest import REPO as ROOT


def test_params_yaml_equals_dataclass_defaults():
    on_disk = yaml.safe_load((ROOT / "params.yaml").read_text())
    defaults = to_dict(Params())

    def walk(a, b, path=""):
        assert set(a) == set(b), f"{path or 'top level'}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            key = f"{path}.{k}" if path else k
            if isinstance(a[k], dict) and not key.startswith("profiles"):
                walk(a[k], b[k], key)
            else:
                va, vb = a[k], b[k]
                if isinstance(va, list):
                    va, vb = [float(x) for x in va], [float(x) for x in vb]
                elif isinstance(va, (int, float)) and not isinstance(va, bool):
                    va, vb = float(va), float(vb)
                assert va == vb, f"{key}: params.yaml {a[k]!r} vs dataclass default {b[k]!r}"

    walk(on_disk, defaults)
    assert load_params(ROOT / "params.yaml") == Params()


def test_unknown_key_is_named():
    with pytest.raises(ParamsError, match=r"qa\.max_area_shar: unknown key"):
        QAParams.from_dict({**QAParams().to_dict(), "max_area_shar": 0.2})


def test_bad_enum_is_named():
    d = to_dict(Params())
    d["diff"]["method"] = "metirc"
    with pytest.raises(ParamsError, match=r"diff\.method: 'metirc' is not one of"):
        Params.from_dict(d)
    d = to_dict(Params())
    d["model"]["input"] = "rgbd"
    with pytest.raises(ParamsError, match=r"model\.input"):
        Params.from_dict(d)


def test_view_scales_must_be_positive_factors():
    for block in ("inference",):
        for bad in ([], [1.0, 0.0], [-0.6]):
            d = to_dict(Params())
            d[block]["view_scales"] = bad
            with pytest.raises(ParamsError, match=rf"{block}\.view_scales"):
                Params.from_dict(d)
        d = to_dict(Params())
        d[block]["view_scales"] = [1.0, 0.6]
        assert getattr(Params.from_dict(d), block).view_scales == (1.0, 0.6)


def test_inference_settings_refuse_what_no_caller_could_run():
    """Every bad inference value is refused by name: from params.yaml, from a model file, from an argument."""
    from autograsp.config.inference import LEGACY, InferenceParams, settings_from

    for key, bad in (
        ("score_threshold", float("nan")),
        ("score_threshold", 1.5),
        ("top_k", 0),
        ("nms_iou", 0.0),
        ("covered_rise_m", -0.01),
        ("covered_scan_m", float("inf")),
        ("view", "tiles"),
        ("view_scales", [1.0, float("nan")]),
    ):
        d = to_dict(Params())
        d["inference"][key] = bad
        with pytest.raises(ParamsError, match=rf"inference\.{key}"):
            Params.from_dict(d)
        with pytest.raises(ParamsError, match=rf"model\.pt: inference\.{key}"):
            settings_from({**InferenceParams().to_dict(), key: bad}, "model.pt")
        with pytest.raises(ParamsError, match=rf"inference\.{key}"):
            InferenceParams().overridden(**{key: bad})
    assert settings_from(None, "old.pt") is LEGACY and LEGACY.view == "centre"
    with pytest.raises(ParamsError, match=r"old\.pt: inference settings must be a mapping"):
        settings_from([1, 2], "old.pt")
    s = InferenceParams().overridden(view_scales=(1.4, 0.5), workspace="support", top_k=None)
    assert s.view_scales == (1.4, 0.5) and s.workspace == "support" and s.top_k == 10


def test_an_unquoted_off_in_yaml_is_the_choice_off(tmp_path):
    """PyYAML reads ``hollow: off`` as False (YAML 1.1); a choice named "off" takes it, a bool anywhere else is
    still refused by name."""
    text = (ROOT / "params.yaml").read_text().replace("  hollow: rim ", "  hollow: off ", 1)
    assert "hollow: off" in text
    (tmp_path / "params.yaml").write_text(text)
    assert yaml.safe_load(text)["grasps"]["hollow"] is False
    assert load_params(tmp_path / "params.yaml").grasps.hollow == "off"
    d = to_dict(Params())
    d["diff"]["method"] = False
    with pytest.raises(ParamsError, match=r"diff\.method: False is not one of"):
        Params.from_dict(d)


def test_missing_and_wrong_type_are_named():
    d = DiffParams().to_dict()
    del d["min_m"]
    with pytest.raises(ParamsError, match=r"diff\.min_m: missing"):
        DiffParams.from_dict(d)
    d = to_dict(Params())
    d["refine"]["open_px"] = "five"
    with pytest.raises(ParamsError, match=r"refine\.open_px: expected an integer"):
        Params.from_dict(d)
    d = to_dict(Params())
    d["augment"]["with_depth"] = 1
    with pytest.raises(ParamsError, match=r"augment\.with_depth"):
        Params.from_dict(d)


def test_profiles_overlay_and_check():
    d = to_dict(Params())
    d["train"]["profile"] = "paper"
    m, t = Params.from_dict(d).effective_model_train()
    assert m.backbone == "resnet50" and t.iterations == 50000 and t.device == "cuda"
    d["profiles"]["paper"]["bogus"] = 1
    with pytest.raises(ParamsError, match="profiles.paper.bogus"):
        Params.from_dict(d)
    d = to_dict(Params())
    d["train"]["profile"] = "gpu"
    with pytest.raises(ParamsError, match="train.profile"):
        Params.from_dict(d)


def test_blocks_are_frozen():
    p = Params()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.qa.min_area_px = 3  # type: ignore[misc]


def test_a_bad_gripper_value_names_its_full_key_path(tmp_path):
    # GripperParams checks itself in __post_init__: its ValueError used to escape unnamed ("gripper: ...")
    d = to_dict(Params())
    d["trials"]["gripper"]["force_n"] = -1.0
    with pytest.raises(ParamsError, match=r"^trials\.gripper\.force_n: must be positive$"):
        Params.from_dict(d)
    d["trials"]["gripper"]["force_n"] = 40.0
    d["trials"]["gripper"]["hold_s"] = -0.5
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(d))
    with pytest.raises(ParamsError, match=r"params\.yaml: trials\.gripper\.hold_s: must be >= 0"):
        load_params(tmp_path / "params.yaml")


def test_sub_block_checks_name_the_keys():
    from autograsp.config import GripperParams, SimParams

    d = SimParams().to_dict()
    d["normalised8"] = {"depth_min_m": 1.0, "depth_max_m": 0.5}
    with pytest.raises(ParamsError, match=r"^sim\.normalised8\.depth_min_m, sim\.normalised8\.depth_max_m: need"):
        SimParams.from_dict(d)
    with pytest.raises(ParamsError, match=r"^trials\.gripper\.lift_m: must be positive"):
        GripperParams.from_dict({**GripperParams().to_dict(), "lift_m": 0.0})
    with pytest.raises(ValueError, match=r"^max_opening_m: must be positive"):  # built in code: no block path
        GripperParams(max_opening_m=0.0)


# every name the one-module config.py gave, still importable from autograsp.config
OLD_NAMES = (
    "ParamsError",
    "to_dict",
    "FaultParams",
    "D435Params",
    "ToFParams",
    "Normalised8Params",
    "RGBDriftParams",
    "HeapParams",
    "SimParams",
    "IngestParams",
    "DiffParams",
    "RefineParams",
    "GraspParams",
    "QAParams",
    "ValidityParams",
    "AugmentParams",
    "ModelParams",
    "TrainParams",
    "FinetuneParams",
    "EvaluateParams",
    "GripperParams",
    "TrialsParams",
    "Params",
    "load_params",
)


def test_every_name_imports_from_the_package_and_only_its_module_runs():
    import subprocess
    import sys

    import autograsp.config as C

    assert set(OLD_NAMES) <= set(C.__all__)
    for name in C.__all__:
        assert getattr(C, name).__module__.startswith("autograsp.config.")
    # what dvc.yaml's config deps assume: importing one block's name loads its module (and the core) only
    code = (
        "import sys; from autograsp.config import TrialsParams; "
        "print(sorted(m for m in sys.modules if m.startswith('autograsp.config.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['autograsp.config.core', 'autograsp.config.trials']"


def test_core_examples():
    import doctest

    from autograsp.config import core

    res = doctest.testmod(core, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0 and res.attempted >= 2
