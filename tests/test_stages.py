import yaml

from autograsp.config import Params, to_dict
from conftest import REPO


def test_profiles_override_only_their_keys():
    p = Params()
    model, tr = p.effective_model_train()
    assert model == p.model and tr == p.train  # cpu: as written
    d = to_dict(p)
    d["train"]["iterations"] = 3000  # what `dvc exp run -S train.iterations=3000` does
    assert Params.from_dict(d).effective_model_train()[1].iterations == 3000
    d["train"]["profile"] = "paper"
    model, tr = Params.from_dict(d).effective_model_train()
    assert model.backbone == "resnet50" and tr.iterations == 50000 and tr.device == "cuda"
    assert model.anchor_sizes == (8, 16, 24, 28) and tr.lr == 1e-4


def test_a_change_reruns_only_what_it_affects():
    dvc = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    # a refine change must not rerun the simulator or ingest
    for stage in ("simulate", "ingest"):
        assert not any(str(k).startswith(("refine", "diff", "grasps", "qa")) for k in dvc[stage]["params"])
    # switching the label source reruns train and evaluate only
    for stage in ("simulate", "ingest", "masks", "grasps", "qa", "augment"):
        assert not any(str(k).startswith("train") for k in dvc[stage]["params"])
    # the label code does not rerun the simulator; the detector code does not rerun labelling
    assert "src/autograsp/label" not in dvc["simulate"]["deps"]
    for stage in ("masks", "grasps", "qa", "augment"):
        assert "src/autograsp/model" not in dvc[stage]["deps"]
