"""DVC stage `train`: the grasp detector on the augmented train shards -> models/detector.pt, reports/train/.

``torchrun --nproc_per_node N stages/train.py`` trains data-parallel on N processes (GPUs, or CPU with
gloo); rank 0 alone writes the outputs. ``train.processes: N`` makes a plain run (``dvc repro``) start
itself that way."""

import subprocess
import sys

import torch

from _common import ROOT, logger, params, path

from autograsp import paths as P
from autograsp.io import schemas
from autograsp.io.tables import read_table, write_json
from autograsp.model.anchors import with_fitted_anchors
from autograsp.model.detector import DetectorConfig
from autograsp.model.distributed import from_env
from autograsp.model.tiles import training_input_m_per_px_of_shards
from autograsp.model.train import train


def main() -> None:
    p = params()
    dist = from_env()
    log = logger("train" if dist.world == 1 else f"train {dist.rank}/{dist.world}")
    model_p, tr = p.effective_model_train()
    if tr.processes > 1 and dist.world == 1:
        log.info("train.processes %d: torchrun --standalone --nproc_per_node %d", tr.processes, tr.processes)
        sys.exit(subprocess.call([sys.executable, "-m", "torch.distributed.run", "--standalone",
                                  "--nproc_per_node", str(tr.processes), __file__]))
    torch.set_num_threads(tr.threads)
    frames = read_table(path(P.FRAMES), schemas.FRAMES)
    scales = sorted(set(frames.loc[frames["split"] == "train", "depth_scale_m"]))
    if model_p.input == "rgd" and len(scales) > 1:
        sys.exit(f"train: model.input rgd needs one depth scale, the train recordings have {scales}")
    cfg = DetectorConfig.from_params(model_p, p.augment, scales[0] if scales else 0.001,  # + metres per pixel:
                                     training_input_m_per_px_of_shards(
                                         path(P.AUGMENTED) / "train", frames,
                                         root=ROOT if model_p.input == "rgh" else None))
    cfg = with_fitted_anchors(cfg, path(P.AUGMENTED) / "train", tr.labels, log=log.info)
    summary = train(path(P.AUGMENTED) / "train", cfg, tr.labels, tr.iterations, tr.batch_size, tr.lr, p.seed + tr.seed, schedule=tr.schedule,
                    warmup_steps=tr.warmup_steps, device=tr.device,
                    out_path=path(P.MODEL), resume_path=path(P.CHECKPOINTS) / "last.pt", live_dir=path(P.TRAIN_LIVE),
                    checkpoint_every=tr.checkpoint_every, log=log.info, data=tr.data,
                    shuffle_buffer=tr.shuffle_buffer, loader_workers=tr.loader_workers, dist=dist,
                    background=path(P.AUGMENTED) / "background")
    if not dist.main:
        return
    timing = summary.pop("timing")
    net = {"backbone": cfg.backbone} if cfg.family == "frcnn" else {"family": cfg.family}  # frcnn: as before
    write_json(path(P.TRAIN_SUMMARY), {**summary, "profile": tr.profile, "labels": tr.labels, **net})
    write_json(path(P.TRAIN_TIMING), timing)
    log.info("%s; %.0f s, %.1f images/s", summary, timing["seconds"], timing["images_per_s"])


if __name__ == "__main__":
    main()
