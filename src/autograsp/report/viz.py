"""Figures and overlays (matplotlib for figures, OpenCV for drawing on images)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from autograsp.core import rect as R


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "autograsp"
    return plt


def depth_to_rgb(depth_m: np.ndarray) -> np.ndarray:
    """Colour-map a depth image (metres; 0 = no reading, drawn black)."""
    valid = depth_m > 0
    if not valid.any():
        return np.zeros((*depth_m.shape, 3), np.uint8)
    lo, hi = np.percentile(depth_m[valid], [1, 99])
    g = np.clip((depth_m - lo) / max(hi - lo, 1e-6), 0, 1)
    img = cv2.applyColorMap((255 * (1 - g)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1].copy()
    img[~valid] = 0
    return img


def draw_rects(rgb: np.ndarray, rects, color=(255, 60, 60), thickness: int = 1) -> np.ndarray:
    """Draw grasp rectangles: jaw sides (along w) in ``color``, closing sides thin and grey."""
    out = rgb.copy()
    for q in R.to_corners(rects):
        p = np.round(q).astype(np.int32)
        cv2.line(out, tuple(p[0]), tuple(p[1]), (200, 200, 200), 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[2]), tuple(p[3]), (200, 200, 200), 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[1]), tuple(p[2]), color, thickness + 1, cv2.LINE_AA)
        cv2.line(out, tuple(p[3]), tuple(p[0]), color, thickness + 1, cv2.LINE_AA)
    return out


def overlay_mask(rgb: np.ndarray, mask: np.ndarray, color=(0, 255, 255), alpha: float = 0.4) -> np.ndarray:
    out = rgb.copy()
    m = mask.astype(bool)
    out[m] = (out[m] * (1 - alpha) + np.array(color) * alpha).astype(np.uint8)
    return out


def sim_preview(raw_dir, out_png, per_split: int = 3) -> None:
    """Contact sheet: RGB and depth of a few frames of the first sequence of each split."""
    from autograsp.io.camera import read_camera
    from autograsp.io.images import read_depth, read_rgb

    plt = _plt()
    raw = Path(raw_dir)
    panels = []
    for split in ("train", "test"):
        seqs = sorted(p for p in (raw / split).glob("*") if p.is_dir())
        if not seqs:
            continue
        seq = seqs[0]
        cam = read_camera(seq / "camera.json")
        frames = sorted((seq / "rgb").glob("*.png"))
        for f in [frames[i] for i in np.linspace(0, len(frames) - 2, per_split).astype(int)]:
            panels.append(
                (
                    f"{split}/{seq.name}/{f.stem}",
                    read_rgb(f),
                    depth_to_rgb(read_depth(seq / "depth" / f.name, cam.depth_scale_m, cam.depth_offset_m)),
                )
            )
    fig, ax = plt.subplots(2, len(panels), figsize=(3.2 * len(panels), 5.2), squeeze=False)
    for i, (title, rgb, dep) in enumerate(panels):
        ax[0, i].imshow(rgb)
        ax[0, i].set_title(title, fontsize=8)
        ax[1, i].imshow(dep)
        for a in ax[:, i]:
            a.axis("off")
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Software": None})
    plt.close(fig)


def thumbnail(rgb: np.ndarray, mask: np.ndarray | None, rects, width: int = 240) -> np.ndarray:
    img = rgb if mask is None else overlay_mask(rgb, mask)
    img = draw_rects(img, rects, thickness=1)
    s = width / img.shape[1]
    return cv2.resize(img, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)


def write_qa_page(out_dir, items: list[dict], note: str = "") -> None:
    """An offline HTML page of thumbnails, rejected pairs first with their reasons.

    ``items``: dicts with pair_id, keep, reasons, thumb (RGB uint8 array), and info (short text); ``note``: a
    line shown under the headline (the stage's 'QA kept k of n train pairs: reasons ...'), '' none.
    """
    import html

    from autograsp.io.images import write_rgb

    out = Path(out_dir)
    (out / "thumbs").mkdir(parents=True, exist_ok=True)
    items = sorted(items, key=lambda it: (it["keep"], it["pair_id"]))
    n_rej = sum(not it["keep"] for it in items)
    cards = []
    for it in items:
        name = it["pair_id"].replace("/", "_") + ".png"
        write_rgb(out / "thumbs" / name, it["thumb"])
        cls = "keep" if it["keep"] else "reject"
        why = html.escape(it["reasons"].replace(";", ", ")) if it["reasons"] else "kept"
        cards.append(
            f'<figure class="{cls}" data-pair-id="{html.escape(it["pair_id"])}"><img src="thumbs/{name}" loading="lazy">'
            f"<figcaption><b>{html.escape(it['pair_id'])}</b><br>{why}<br>"
            f"<small>{html.escape(it.get('info', ''))}</small></figcaption></figure>"
        )
    page = f"""<!doctype html><meta charset="utf-8"><title>autograsp QA</title>
<style>body{{font-family:sans-serif;margin:1em}} figure{{display:inline-block;margin:4px;padding:4px;
width:244px;vertical-align:top;font-size:12px}} .reject{{background:#fdd}} .keep{{background:#dfd}}
img{{width:240px}}</style>
<h1>QA: {n_rej} rejected of {len(items)} pairs</h1>
{f'<p class="note"><b>{html.escape(note)}</b></p>' if note else ""}
<p>Rejected pairs first, with their reasons. Mask in cyan, auto rectangles in red. To keep or reject pairs
by hand, open this page with <code>autograsp review</code> (or add <code>pair_id,reason</code> to
<code>qa/rejects.csv</code>), then run <code>dvc repro</code>.</p>
{"".join(cards)}
"""
    (out / "index.html").write_text(page)


def pipeline_figure(out_png, depth_before, depth_after, change, mask, spine, rects, rgb, title="") -> None:
    """The seed's Figures 3 and 4 in one: depth before/after, difference, refined mask, skeleton with the
    fitted line and grasp centres, RGB with rectangles."""
    plt = _plt()
    fig, ax = plt.subplots(2, 3, figsize=(12, 6.6))
    ax = ax.ravel()
    ax[0].imshow(depth_to_rgb(depth_before))
    ax[0].set_title("depth, frame t")
    ax[1].imshow(depth_to_rgb(depth_after))
    ax[1].set_title("depth, frame t+1")
    ax[2].imshow(change, cmap="gray")
    ax[2].set_title("depth difference (raw change)")
    ax[3].imshow(mask, cmap="gray")
    ax[3].set_title("refined mask")
    ax[4].imshow(mask, cmap="gray", alpha=0.35)
    if spine is not None:
        sk = spine.skeleton_xy
        ax[4].plot(sk[:, 0], sk[:, 1], "s", ms=1.2, color="orange")
        ax[4].plot([spine.p0[0], spine.p1[0]], [spine.p0[1], spine.p1[1]], "-", color="red", lw=1.5)
    r = R.as_rects(rects)
    ax[4].plot(r[:, 0], r[:, 1], "o", ms=3, color="cyan")
    ax[4].set_title("Lee skeleton, line fit, grasp centres")
    ax[5].imshow(draw_rects(rgb, rects, thickness=1))
    ax[5].set_title("grasp rectangles on RGB frame t")
    ys, xs = np.nonzero(mask)
    if len(xs):
        pad = 40
        for a in ax[3:5]:
            a.set_xlim(max(xs.min() - pad, 0), min(xs.max() + pad, mask.shape[1]))
            a.set_ylim(min(ys.max() + pad, mask.shape[0]), max(ys.min() - pad, 0))
    for a in ax:
        a.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=80, metadata={"Software": None})
    plt.close(fig)
