"""DVC stage `train`: the grasp detector on the augmented train shards -> models/detector.pt, reports/train/."""

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, logger, params  # noqa: E402

from autograsp.augment import read_shards  # noqa: E402
from autograsp.io.tables import write_json  # noqa: E402
from autograsp.model.detector import DetectorConfig  # noqa: E402
from autograsp.model.train import train  # noqa: E402


def effective(p: dict) -> tuple[dict, dict]:
    """model.* and train.* with the chosen profile's keys laid over them."""
    prof = p["profiles"][p["train"]["profile"]]
    model = {**p["model"], **{k: v for k, v in prof.items() if k in p["model"]}}
    tr = {**p["train"], **{k: v for k, v in prof.items() if k in p["train"]}}
    return model, tr


def main() -> None:
    p = params()
    log = logger("train")
    model_p, tr = effective(p)
    torch.set_num_threads(int(tr["threads"]))
    cfg = DetectorConfig.from_dict({**model_p, "size": p["augment"]["size"], "crop_px": p["augment"]["crop_px"]})
    table = read_shards(ROOT / "data/augmented/train")
    summary = train(table, cfg, tr["labels"], tr["iterations"], tr["batch_size"], tr["lr"], p["seed"],
                    device=tr["device"], out_path=ROOT / "models/detector.pt",
                    resume_path=ROOT / "models/checkpoints/last.pt", live_dir=ROOT / "reports/train",
                    checkpoint_every=tr["checkpoint_every"], log=log.info)
    write_json(ROOT / "reports/train/summary.json", {**summary, "profile": tr["profile"], "labels": tr["labels"],
                                                      "backbone": cfg.backbone})
    log.info("%s", summary)


if __name__ == "__main__":
    main()
