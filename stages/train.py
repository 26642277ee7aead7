"""DVC stage `train`: the grasp detector on the augmented train shards -> models/detector.pt, reports/train/.

``torchrun --nproc_per_node N stages/train.py`` trains data-parallel on N processes (GPUs, or CPU with
gloo); rank 0 alone writes the outputs. ``train.processes: N`` makes a plain run (``dvc repro``) start
itself that way.

With no train image holding a label (QA kept no train pair: reports/labels.json ``train_kept`` 0) it trains
nothing and says so: models/detector.pt is the network as built (backbone weights, seeded heads, 0 steps),
reports/train/plots an empty folder, metrics.json and summary.json null losses with a ``<key>_reason``."""

import subprocess
import sys

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_json
from autograsp.model.anchors import shard_rects, with_fitted_anchors
from autograsp.model.detector import DetectorConfig
from autograsp.model.distributed import from_env
from autograsp.model.tiles import training_input_m_per_px_of_shards
from autograsp.model.train import save_checkpoint, train

NO_IMAGES = (
    "no train image has a {labels} label: QA kept no train pair (reports/labels.json train_kept, "
    "train_reasons; reports/qa/index.html), or no train frame has manual labels"
)


def write_untrained(cfg: DetectorConfig, labels: str, seed: int, log) -> None:
    """The train stage's outputs when nothing can be trained: the detector as built (seeded, 0 steps),
    an empty plots folder, and metrics / summary with null losses and their reason (strict JSON)."""
    from autograsp.model.detector import build_detector

    why = NO_IMAGES.format(labels=labels)
    torch.manual_seed(seed)
    save_checkpoint(
        path(P.MODEL),
        build_detector(cfg, log=log.info),
        None,
        0,
        cfg,
        dict(labels=labels, iterations=0, seed=seed, data=""),
        [],
    )
    path(P.TRAIN_PLOTS).mkdir(parents=True, exist_ok=True)
    write_json(path(P.TRAIN_METRICS), {"step": 0, "loss": None, "loss_reason": why})
    write_json(
        path(P.TRAIN_SUMMARY),
        {
            "images": 0,
            "steps": 0,
            "labels": labels,
            "trained": False,
            "loss_first_10pct": None,
            "loss_first_10pct_reason": why,
            "loss_last_10pct": None,
            "loss_last_10pct_reason": why,
        },
    )
    log.warning("nothing to train: %s; %s is the untrained network (evaluate and trials run it)", why, P.MODEL)


def main() -> None:
    p = params()
    dist = from_env()
    log = logger("train" if dist.world == 1 else f"train {dist.rank}/{dist.world}")
    model_p, tr = p.effective_model_train()
    if tr.processes > 1 and dist.world == 1:
        log.info("train.processes %d: torchrun --standalone --nproc_per_node %d", tr.processes, tr.processes)
        sys.exit(
            subprocess.call(
                [
                    sys.executable,
                    "-m",
                    "torch.distributed.run",
                    "--standalone",
                    "--nproc_per_node",
                    str(tr.processes),
                    __file__,
                ]
            )
        )
    torch.set_num_threads(tr.threads)
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    scales = sorted(set(frames.loc[frames["split"] == "train", "depth_scale_m"]))
    if model_p.input == "rgd" and len(scales) > 1:
        sys.exit(f"train: model.input rgd needs one depth scale, the train recordings have {scales}")
    cfg = DetectorConfig.from_params(
        model_p,
        p.augment,
        scales[0] if scales else 0.001,  # + metres per pixel:
        training_input_m_per_px_of_shards(
            path(P.AUGMENTED) / "train", frames, root=ROOT if model_p.input == "rgh" else None
        ),
    )
    if not len(shard_rects(path(P.AUGMENTED) / "train", tr.labels)):
        if dist.main:
            write_untrained(cfg, tr.labels, p.seed + tr.seed, log)
        return
    cfg = with_fitted_anchors(cfg, path(P.AUGMENTED) / "train", tr.labels, log=log.info)
    summary = train(
        path(P.AUGMENTED) / "train",
        cfg,
        tr,
        p.seed + tr.seed,
        out_path=path(P.MODEL),
        resume_path=path(P.CHECKPOINTS) / "last.pt",
        live_dir=path(P.TRAIN_LIVE),
        log=log.info,
        dist=dist,
        background=path(P.AUGMENTED) / "background",
    )
    if not dist.main:
        return
    timing = summary.pop("timing")
    net = {"backbone": cfg.backbone} if cfg.family == "frcnn" else {"family": cfg.family}  # frcnn: as before
    write_json(path(P.TRAIN_SUMMARY), {**summary, "profile": tr.profile, "labels": tr.labels, **net})
    write_json(path(P.TRAIN_TIMING), timing)
    log.info("%s; %.0f s, %.1f images/s", summary, timing["seconds"], timing["images_per_s"])


if __name__ == "__main__":
    main()
