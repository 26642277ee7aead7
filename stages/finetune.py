"""DVC stage `finetune`: models/detector.pt fine-tuned on the manual labels of `finetune.frames` train frames
-> models/final.pt (detector.pt's weights with frames 0), reports/finetune.json. final.pt is the released
model: it carries the `inference` block, the settings evaluate, the trials and `autograsp predict` run it with
(an inference change reruns this stage, a copy with frames 0, never the training)."""

import torch

from _common import logger, params, path

from autograsp import paths as P
from autograsp.augment import read_shards
from autograsp.io.tables import write_json
from autograsp.model.finetune import finetune, release_checkpoint


def main() -> None:
    p = params()
    log = logger("finetune")
    ft, tr = p.finetune, p.effective_model_train()[1]
    out = path(P.FINAL_MODEL)
    if ft.frames == 0:
        release_checkpoint(path(P.MODEL), out, p.inference)
        write_json(path(P.FINETUNE_REPORT), {"frames": 0, "steps": 0, "frame_keys": []})
        log.info("finetune.frames 0: %s is %s with the inference settings", P.FINAL_MODEL, P.MODEL)
        return
    torch.set_num_threads(tr.threads)
    table = read_shards(path(P.AUGMENTED) / "train")
    summary = finetune(
        table,
        path(P.MODEL),
        ft.frames,
        ft.iterations,
        tr.batch_size,
        ft.lr,
        p.seed + tr.seed,
        schedule=ft.schedule,
        warmup_steps=ft.warmup_steps,
        device=tr.device,
        out_path=out,
        log=log.info,
    )
    release_checkpoint(out, out, p.inference)
    summary.pop("timing")
    write_json(path(P.FINETUNE_REPORT), summary)
    log.info("fine-tuned on %d frames (%d images), %d steps", summary["frames"], summary["images"], summary["steps"])


if __name__ == "__main__":
    main()
