# The pipeline. Each stage lists exactly what it reads: its code (tests/test_dvc_deps.py walks each stage's
# imports), its data (src/autograsp/paths.py, checked by the same test) and its params keys.
# Of src/autograsp/config/ a stage lists the core, the whole-file check (params.py) and the modules of the
# blocks it reads or imports, not every block's: a new key in one block makes only its readers stale.
vars:
  - params.yaml

stages:
  simulate:
    cmd: python stages/simulate.py
    deps:
      - stages/simulate.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/judge/reference.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/core.py
      - src/autograsp/config/domain.py
      - src/autograsp/config/heap.py
      - src/autograsp/config/mixed.py
      - src/autograsp/config/params.py
      - src/autograsp/config/sensor.py
      - src/autograsp/config/sim.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/judge/shapes.py
      - src/autograsp/sim/domain.py
      - src/autograsp/report/viz.py
      - src/autograsp/io
      - src/autograsp/sim/__init__.py
      - src/autograsp/sim/camera.py
      - src/autograsp/sim/pipeline.py
      - src/autograsp/sim/record.py
      - src/autograsp/sim/scene.py
      - src/autograsp/sim/sensor.py
      - src/autograsp/sim/texture.py
      - src/autograsp/core/__init__.py
      - src/autograsp/judge/__init__.py
      - src/autograsp/report/__init__.py
    params:
      - seed
      - workers
      - sim
    outs:
      - ${sim.out_dir}
      - reports/sim/preview.png

  ingest:
    cmd: python stages/ingest.py
    deps:
      - stages/ingest.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/core.py
      - src/autograsp/config/ingest.py
      - src/autograsp/config/params.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/io
      - src/autograsp/core/__init__.py
      - ${ingest.raw_dir}
    params:
      - ingest.raw_dir
    outs:
      - data/frames.parquet
      - data/manual.parquet
    metrics:
      - reports/ingest.json:
          cache: false

  masks:
    cmd: python stages/masks.py
    deps:
      - stages/masks.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/plane.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/core.py
      - src/autograsp/config/label.py
      - src/autograsp/config/params.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/io
      - src/autograsp/label
      - src/autograsp/core/__init__.py
      - data/frames.parquet
      - ${ingest.raw_dir}
    params:
      - workers
      - diff
      - refine
    outs:
      - data/masks
      - data/pairs.parquet

  grasps:
    cmd: python stages/grasps.py
    deps:
      - stages/grasps.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/plane.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/core.py
      - src/autograsp/config/label.py
      - src/autograsp/config/params.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/io
      - src/autograsp/label
      - src/autograsp/core/__init__.py
      - data/frames.parquet
      - data/pairs.parquet
      - data/masks
      - ${ingest.raw_dir}
    params:
      - workers
      - diff
      - grasps
    outs:
      - data/grasps.parquet
      - data/spines.parquet

  qa:
    cmd: python stages/qa.py
    deps:
      - stages/qa.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/plane.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/core.py
      - src/autograsp/config/label.py
      - src/autograsp/config/params.py
      - src/autograsp/config/qa.py
      - src/autograsp/config/validity.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/qa.py
      - src/autograsp/judge/shapes.py
      - src/autograsp/judge/validity.py
      - src/autograsp/judge/label_quality.py
      - src/autograsp/report/label_figures.py
      - src/autograsp/report/viz.py
      - src/autograsp/io
      - src/autograsp/label
      - src/autograsp/core/__init__.py
      - src/autograsp/judge/__init__.py
      - src/autograsp/report/__init__.py
      - data/frames.parquet
      - data/pairs.parquet
      - data/spines.parquet
      - data/grasps.parquet
      - data/manual.parquet
      - data/masks
      - qa/rejects.csv
      - ${ingest.raw_dir}
    params:
      - qa
      - validity
      - diff
      - refine
      - grasps
    outs:
      - data/qa.parquet
      - reports/qa
      - reports/figures/labels
    metrics:
      - reports/labels.json:
          cache: false

  augment:
    cmd: python stages/augment.py
    deps:
      - stages/augment.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/height.py
      - src/autograsp/scene/plane.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/augment.py
      - src/autograsp/config/core.py
      - src/autograsp/config/model.py
      - src/autograsp/config/params.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/augment.py
      - src/autograsp/io
      - src/autograsp/core/__init__.py
      - src/autograsp/core/views.py
      - src/autograsp/scene/__init__.py
      - data/frames.parquet
      - data/pairs.parquet
      - data/qa.parquet
      - data/grasps.parquet
      - data/manual.parquet
      - ${ingest.raw_dir}
    params:
      - seed
      - workers
      - augment
      - model.input
    outs:
      - data/augmented

  train:
    cmd: python stages/train.py
    deps:
      - stages/train.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/height.py
      - src/autograsp/scene/plane.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/augment.py
      - src/autograsp/config/core.py
      - src/autograsp/config/model.py
      - src/autograsp/config/params.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/augment.py
      - src/autograsp/io
      - src/autograsp/model
      - src/autograsp/core/__init__.py
      - src/autograsp/core/views.py
      - src/autograsp/scene/__init__.py
      - data/augmented
      - data/frames.parquet
    params:
      - seed
      - augment
      - model
      - train
      - profiles
    outs:
      - models/detector.pt
      - reports/train/plots:
          cache: false
    metrics:
      - reports/train/metrics.json:
          cache: false
      - reports/train/summary.json:
          cache: false

  finetune:
    cmd: python stages/finetune.py
    deps:
      - stages/finetune.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/height.py
      - src/autograsp/scene/plane.py
      - src/autograsp/scene/covered.py
      - src/autograsp/scene/workspace.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/augment.py
      - src/autograsp/config/core.py
      - src/autograsp/config/inference.py
      - src/autograsp/config/finetune.py
      - src/autograsp/config/model.py
      - src/autograsp/config/params.py
      - src/autograsp/core/exact.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/augment.py
      - src/autograsp/scene/grasp3d.py
      - src/autograsp/io
      - src/autograsp/model
      - src/autograsp/core/__init__.py
      - src/autograsp/core/views.py
      - src/autograsp/scene/__init__.py
      - models/detector.pt
      - data/augmented
    params:
      - seed
      - finetune
      - inference
      - model
      - train
      - profiles
    outs:
      - models/final.pt
    metrics:
      - reports/finetune.json:
          cache: false

  evaluate:
    cmd: python stages/evaluate.py
    deps:
      - stages/evaluate.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/height.py
      - src/autograsp/scene/plane.py
      - src/autograsp/scene/covered.py
      - src/autograsp/scene/workspace.py
      - src/autograsp/core/exact.py
      - src/autograsp/judge/reference.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/augment.py
      - src/autograsp/config/core.py
      - src/autograsp/config/inference.py
      - src/autograsp/config/domain.py
      - src/autograsp/config/evaluate.py
      - src/autograsp/config/finetune.py
      - src/autograsp/config/heap.py
      - src/autograsp/config/mixed.py
      - src/autograsp/config/model.py
      - src/autograsp/config/params.py
      - src/autograsp/config/sensor.py
      - src/autograsp/config/sim.py
      - src/autograsp/config/validity.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/augment.py
      - src/autograsp/scene/grasp3d.py
      - src/autograsp/judge/shapes.py
      - src/autograsp/judge/validity.py
      - src/autograsp/evaluate.py
      - src/autograsp/report/plots.py
      - src/autograsp/report/viz.py
      - src/autograsp/io
      - src/autograsp/model
      - src/autograsp/core/__init__.py
      - src/autograsp/core/views.py
      - src/autograsp/judge/__init__.py
      - src/autograsp/report/__init__.py
      - src/autograsp/scene/__init__.py
      - models/final.pt
      - data/augmented
      - data/frames.parquet
      - data/manual.parquet
      - data/grasps.parquet
      - data/qa.parquet
      - reports/train/plots
      - ${ingest.raw_dir}
    params:
      - seed
      - evaluate
      - validity
      - sim.jaw_width_m
      - sim.manual_open_factor
      - train.labels
      - train.threads
      - finetune.frames
    outs:
      - data/eval
      - reports/figures/predictions.png
      - reports/figures/loss_curves.png
      - reports/figures/valid_vs_threshold.png
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/plots/valid_vs_threshold.csv:
          cache: false
          x: threshold
          y: valid_rate

  # Grasps executed by a simulated gripper on the test scenes rebuilt from the truth. Its metrics live in
  # their own file (reports/metrics.json is evaluate's): `dvc metrics diff` lists both, so
  # grasp_success_rate and clearance_rate compare auto- and manual-label runs like the evaluate metrics.
  trials:
    cmd: python stages/trials.py
    deps:
      - stages/trials.py
      - stages/_common.py
      - src/autograsp/__init__.py
      - src/autograsp/scene/height.py
      - src/autograsp/scene/plane.py
      - src/autograsp/scene/covered.py
      - src/autograsp/scene/workspace.py
      - src/autograsp/core/exact.py
      - src/autograsp/judge/reference.py
      - src/autograsp/augment.py
      - src/autograsp/config/mixed.py
      - src/autograsp/scene/grasp3d.py
      - src/autograsp/config/__init__.py
      - src/autograsp/config/augment.py
      - src/autograsp/config/core.py
      - src/autograsp/config/inference.py
      - src/autograsp/config/domain.py
      - src/autograsp/config/heap.py
      - src/autograsp/config/model.py
      - src/autograsp/config/params.py
      - src/autograsp/config/sensor.py
      - src/autograsp/config/trials.py
      - src/autograsp/core/keys.py
      - src/autograsp/paths.py
      - src/autograsp/core/rect.py
      - src/autograsp/core/seeding.py
      - src/autograsp/judge/shapes.py
      - src/autograsp/sim/domain.py
      - src/autograsp/trials
      - src/autograsp/report/viz.py
      - src/autograsp/io
      - src/autograsp/model/__init__.py
      - src/autograsp/model/data.py
      - src/autograsp/model/detector.py
      - src/autograsp/model/grconv.py
      - src/autograsp/model/onnx.py
      - src/autograsp/model/predict.py
      - src/autograsp/model/tiles.py
      - src/autograsp/sim/__init__.py
      - src/autograsp/sim/camera.py
      - src/autograsp/sim/gripper.py
      - src/autograsp/sim/rebuild.py
      - src/autograsp/sim/record.py
      - src/autograsp/sim/scene.py
      - src/autograsp/sim/sensor.py
      - src/autograsp/sim/texture.py
      - src/autograsp/core/__init__.py
      - src/autograsp/core/views.py
      - src/autograsp/judge/__init__.py
      - src/autograsp/report/__init__.py
      - src/autograsp/scene/__init__.py
      - models/final.pt
      - data/frames.parquet
      - data/manual.parquet
      - ${ingest.raw_dir}
    params:
      - seed
      - trials
    outs:
      - data/trials.parquet
      - reports/figures/trials.png
    metrics:
      - reports/trials.json:
          cache: false

plots:
  - reports/train/plots/metrics:
      x: step
  - reports/plots/finetune_curve.csv:   # written by tools/exp_table.py finetune from the ft* experiments
      x: frames_used
      y: valid_rate
      title: valid rate against the manual frames fine-tuned on (0 = auto labels only)
