"""Seconds per simulated grasp trial on a rebuilt scene. Prints a table.

Simulates one small pile (320x240 camera, 5 logs, the tests' configuration), then for each frame takes
the expert's manual rectangles (labels_manual/NNNN.txt), lifts them to 3-D with the recorded noisy depth
(``model.predict.grasp_3d``), rebuilds the frame from the truth and runs the gripper on it, one fresh
rebuild per trial. Usage: ``python bench/trials.py [n_trials]``.
"""

import sys
import tempfile
import time
from pathlib import Path

import pybullet as pb

from autograsp import rect as R
from autograsp.io.labelformats import read_cornell
from autograsp.io.images import read_depth
from autograsp.model.predict import grasp_3d
from autograsp.sim.gripper import GripperSpec, camera_grasp_to_world, execute_grasp
from autograsp.sim.rebuild import PileDynamics, load_frame, rebuild_scene
from autograsp.sim.record import SimConfig, simulate_sequence


def main(n_trials: int = 8) -> None:
    cfg = SimConfig(seed=7, logs_min=5, logs_max=5, width=320, height=240, fx=307.5, fy=307.5)
    spec, dyn = GripperSpec(), PileDynamics()
    rows_out = []
    with tempfile.TemporaryDirectory() as tmp:
        seq = Path(tmp) / "pile"
        t = time.perf_counter()
        s = simulate_sequence(seq, cfg, "train", "bench", faults=False)
        t_sim = time.perf_counter() - t
        for frame in range(s["frames"] - 1):
            rows, cam, _ = load_frame(seq, frame)
            depth = read_depth(seq / "depth" / f"{frame:04d}.png", cam.intr.depth_scale_m)
            for g in read_cornell(seq / "labels_manual" / f"{frame:04d}.txt"):
                if len(rows_out) >= n_trials:
                    break
                g3 = grasp_3d(g, depth, cam.intr)
                if g3 is None:
                    continue
                t = time.perf_counter()
                client, bodies = rebuild_scene(rows, dyn)
                t_rebuild = time.perf_counter() - t
                t = time.perf_counter()
                o = execute_grasp(client, spec, *camera_grasp_to_world(g3, cam.T_world_camera), bodies)
                t_trial = time.perf_counter() - t
                pb.disconnect(client)
                rows_out.append((frame, len(rows), o, t_rebuild, t_trial))
    print(f"simulated {s['frames']} frames of {s['logs']} logs in {t_sim:.2f} s")
    print(f"{'trial':>5} {'frame':>5} {'logs':>4} {'ok':>3} {'lifted':>6} {'steps':>5} {'s/rebuild':>9} "
          f"{'s/trial':>7}  reason")
    for i, (frame, n, o, tr, tt) in enumerate(rows_out):
        print(f"{i:>5} {frame:>5} {n:>4} {int(o.success):>3} {o.lifted_id:>6} {o.n_steps:>5} {tr:>9.3f} "
              f"{tt:>7.3f}  {o.reason}")
    if rows_out:
        k = len(rows_out)
        print(f"mean: {sum(r[3] for r in rows_out) / k:.3f} s rebuild + {sum(r[4] for r in rows_out) / k:.3f} s "
              f"per trial ({sum(r[2].success for r in rows_out)}/{k} lifted; pybullet DIRECT, 1 process, "
              f"{1 / dyn.time_step_s:.0f} Hz)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 8)
