"""Domain randomisation (``sim.domain``): the look one simulated pile is recorded with.

A detector trained on one camera pose, one soil texture and one light meets a real camera in another world:
a red plastic bin, a blue torch, a camera 0.5 m above the bin tilted by 30 degrees. With
``sim.domain.randomise`` each randomised pile draws its own :class:`Look` (:func:`draw_look`): the camera's
height, tilt, azimuth and focal length, a plain support of any hue or the soil, any-hue objects (logs keep
their bark), the light's direction and strength, and a tray whose walls stand around the drop square.

The look is drawn from its own stream (``rng_for(seed, split, sequence, "domain")``), so the pile's objects,
their poses and their textures are drawn exactly as without it. The pipeline downstream reads the camera
from each sequence's ``camera.json``, as for real recordings; the tray's walls are static, so they change no
depth between frames, and they are background (id 0) in the truth segmentation.

Conventions: metres, world z up (the support at z = 0), the camera as ``sim/camera.py`` (OpenCV frame).
"""

from __future__ import annotations

import colorsys
import dataclasses
from dataclasses import dataclass

import numpy as np

from autograsp.config.domain import MAX_SURROUND, DomainParams

#: colours drawn per pile for objects 1..MAX_OBJECTS (a fixed count, so the draws do not depend on the pile)
MAX_OBJECTS = 64


@dataclass(frozen=True)
class Look:
    """One pile's drawn look.

    eye, target : (3,) m, world; the camera looks from ``eye`` at ``target`` (``look_at``).
    fx_scale : focal length factor (fx = fy = the simulator's x this).
    ground_rgb : albedo (0..1) of a plain support; None: the soil texture.
    object_rgb : {object id: albedo} for objects given any hue (objects other than logs only).
    light_dir, ambient, diffuse, gain : the renderer's light (``LogPile.render``).
    tray : (half_x, half_y, height) m of the tray's inner walls around the origin; None: no tray.
    sensor : the pile's sensor profile (``sim.domain.sensors``); None: ``sim.sensor``.
    surround : static blocks beyond the tray's place, each ``(cx, cy, half_x, half_y, height, r, g, b)`` (m, and
        an albedo in 0..1); empty: none (``sim.domain.surround_share``).
    """

    eye: tuple
    target: tuple
    fx_scale: float
    ground_rgb: tuple | None
    object_rgb: dict
    light_dir: tuple
    ambient: float
    diffuse: float
    gain: float
    tray: tuple | None
    sensor: str | None = None
    surround: tuple = ()


#: the fixed look's light (``LogPile.render`` without a look)
FIXED_LIGHT = dict(light_dir=(0.4, -0.3, 1.0), ambient=0.45, diffuse=0.6, gain=1.25)


def hsv_rgb(h: float, s: float, v: float) -> tuple[float, float, float]:
    """HSV in [0, 1] -> an RGB albedo in [0, 1].

    >>> hsv_rgb(0.0, 1.0, 0.5)
    (0.5, 0.0, 0.0)
    """
    return tuple(float(c) for c in colorsys.hsv_to_rgb(h, s, v))


def draw_look(d: DomainParams, spread_m: float, rng: np.random.Generator) -> Look:
    """A pile's look from ``rng`` (``rng_for(seed, split, sequence, "domain")``), every draw made whether
    it is used or not, so one range's change moves no other draw.

    >>> from autograsp.core.seeding import rng_for
    >>> lk = draw_look(DomainParams(randomise=True), 0.11, rng_for(0, "train", "pile00", "domain"))
    >>> 0.45 <= lk.eye[2] <= 1.0, 0.85 <= lk.fx_scale <= 1.15
    (True, True)
    """
    height = rng.uniform(*d.height_m)
    tilt = np.radians(rng.uniform(*d.tilt_deg))
    azimuth = rng.uniform(0, 2 * np.pi)
    tx, ty = rng.uniform(-d.target_jitter_m, d.target_jitter_m, 2)
    off = height * np.tan(tilt)
    eye = (float(tx + off * np.cos(azimuth)), float(ty + off * np.sin(azimuth)), float(height))
    fx_scale = float(rng.uniform(*d.fx_scale))
    plain = rng.random() < d.plain_ground_share
    ground = hsv_rgb(rng.random(), rng.uniform(*d.ground_saturation), rng.uniform(*d.ground_value))
    any_hue = rng.random(MAX_OBJECTS) < d.any_colour_share
    hues = rng.random(MAX_OBJECTS)
    sats = rng.uniform(0.15, 0.95, MAX_OBJECTS)
    vals = rng.uniform(0.25, 0.95, MAX_OBJECTS)
    objects = {i + 1: hsv_rgb(hues[i], sats[i], vals[i]) for i in range(MAX_OBJECTS) if any_hue[i]}
    light = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(0.6, 1.5)))
    ambient, diffuse, gain = (float(rng.uniform(*r)) for r in (d.ambient, d.diffuse, d.gain))
    has_tray = rng.random() < d.tray_share
    hx, hy = spread_m + rng.uniform(*d.tray_margin_m, 2)
    tray_h = rng.uniform(*d.tray_height_m)
    u_sensor = rng.random()
    sensor = d.sensors[min(int(u_sensor * len(d.sensors)), len(d.sensors) - 1)] if d.sensors else None
    # drawn after all the rest, so that a look drawn before the surroundings existed stays the same
    surround = draw_surround(d, float(hx), float(hy), rng)
    tray = (float(hx), float(hy), float(tray_h))
    return Look(
        eye=eye,
        target=(float(tx), float(ty), 0.0),
        fx_scale=fx_scale,
        ground_rgb=ground if plain else None,
        object_rgb=objects,
        light_dir=light,
        ambient=ambient,
        diffuse=diffuse,
        gain=gain,
        tray=tray if has_tray else None,
        sensor=sensor,
        surround=surround,
    )


def draw_surround(d: DomainParams, half_x: float, half_y: float, rng: np.random.Generator) -> tuple:
    """Static blocks around a pile whose tray's inner walls (drawn, whether the pile has a tray or not) stand
    ``half_x`` / ``half_y`` from the origin: at a uniform bearing, each block's near side
    ``surround_reach_m`` beyond the walls (plus the walls' 1 cm), axis-aligned, of any hue. What a real bin
    has around it (the next bin, a shelf, a book) rises far above its floor, where a simulated pile had
    only more support. ``MAX_SURROUND`` blocks are drawn every time; the first ``n`` are kept with
    probability ``surround_share`` (none otherwise).

    >>> from autograsp.core.seeding import rng_for
    >>> b = draw_surround(DomainParams(surround_share=1.0), 0.25, 0.3, rng_for(0, "train", "p", "domain"))
    >>> 3 <= len(b) <= 8, all(abs(x) - hx >= 0.26 or abs(y) - hy >= 0.31 for x, y, hx, hy, *_ in b)
    (True, True)
    """
    has = rng.random() < d.surround_share
    n = int(rng.integers(d.surround_blocks[0], d.surround_blocks[1] + 1))
    k = MAX_SURROUND
    bearing = rng.uniform(0, 2 * np.pi, k)
    reach = rng.uniform(*d.surround_reach_m, k)
    side = rng.uniform(*d.surround_size_m, (k, 2))
    height = rng.uniform(*d.surround_height_m, k)
    hue, sat, val = rng.random(k), rng.uniform(0.1, 0.9, k), rng.uniform(0.2, 0.95, k)
    if not has:
        return ()
    out = []
    for i in range(n):
        c, s_ = np.cos(bearing[i]), np.sin(bearing[i])
        hx, hy = side[i] / 2
        # out along the bearing until the block clears the walls' rectangle, grown by the walls and reach, in x or y
        m = 0.01 + reach[i]
        t = min((half_x + m + hx) / max(abs(c), 1e-9), (half_y + m + hy) / max(abs(s_), 1e-9))
        out.append(
            (float(t * c), float(t * s_), float(hx), float(hy), float(height[i]), *hsv_rgb(hue[i], sat[i], val[i]))
        )
    return tuple(out)


def randomised(d: DomainParams, split: str) -> bool:
    """Whether piles of ``split`` draw a look (``sim.domain.randomise``: the train split; the test split keeps
    ``sim.test_eye`` and the fixed look)."""
    return bool(d.randomise) and split == "train"


def apply_camera(cfg, look: Look):
    """``cfg`` (a ``SimConfig``) seen with ``look``'s camera (its eye, target and focal length) and sensor."""
    return dataclasses.replace(
        cfg,
        eye=tuple(look.eye),
        target=tuple(look.target),
        fx=cfg.fx * look.fx_scale,
        fy=cfg.fy * look.fx_scale,
        sensor=look.sensor or cfg.sensor,
    )


def look_dict(look: Look) -> dict:
    """``look`` as plain JSON values (``truth/look.json`` of a randomised sequence; object ids as strings)."""
    d = dataclasses.asdict(look)
    d["object_rgb"] = {str(k): list(v) for k, v in look.object_rgb.items()}
    if look.surround:
        d["surround"] = [list(b) for b in look.surround]
    else:  # a look without surroundings writes the file it wrote before they existed
        del d["surround"]
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
