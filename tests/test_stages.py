import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "stages"))

from train import effective  # noqa: E402


def test_profiles_override_only_their_keys():
    p = yaml.safe_load((REPO / "params.yaml").read_text())
    model, tr = effective(p)
    assert model == p["model"] and tr == p["train"]  # cpu: as written
    p["train"]["iterations"] = 3000  # what `dvc exp run -S train.iterations=3000` does
    assert effective(p)[1]["iterations"] == 3000
    p["train"]["profile"] = "paper"
    model, tr = effective(p)
    assert model["backbone"] == "resnet50" and tr["iterations"] == 50000 and tr["device"] == "cuda"
    assert model["anchor_sizes"] == [8, 16, 24, 28] and tr["lr"] == 1e-4


def test_every_stage_lists_the_params_it_reads():
    dvc = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    assert "sim" in dvc["simulate"]["params"] and "diff" in dvc["masks"]["params"]
    # a refine change must not rerun the simulator or ingest
    for stage in ("simulate", "ingest"):
        assert not any(str(k).startswith(("refine", "diff", "grasps", "qa")) for k in dvc[stage]["params"])
    assert "refine" in dvc["masks"]["params"]
    # switching the label source reruns train and evaluate only
    for stage in ("simulate", "ingest", "masks", "grasps", "qa", "augment"):
        assert not any(str(k).startswith("train") for k in dvc[stage]["params"])
