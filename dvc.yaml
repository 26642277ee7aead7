stages:
  simulate:
    cmd: python stages/simulate.py
    deps:
      - stages/simulate.py
      - src/autograsp/sim
    params:
      - seed
      - workers
      - sim
    outs:
      - data/raw
      - reports/sim/preview.png

  ingest:
    cmd: python stages/ingest.py
    deps:
      - stages/ingest.py
      - src/autograsp/io
      - ${ingest.raw_dir}
    params:
      - ingest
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
      - src/autograsp/label
      - data/frames.parquet
      - data/raw
    params:
      - diff
      - refine
      - workers
    outs:
      - data/masks
      - data/pairs.parquet

  grasps:
    cmd: python stages/grasps.py
    deps:
      - stages/grasps.py
      - src/autograsp/label
      - data/frames.parquet
      - data/pairs.parquet
      - data/masks
    params:
      - grasps
      - workers
    outs:
      - data/grasps.parquet
      - data/spines.parquet

  qa:
    cmd: python stages/qa.py
    deps:
      - stages/qa.py
      - src/autograsp/qa.py
      - src/autograsp/validity.py
      - src/autograsp/labelling_report.py
      - data/frames.parquet
      - data/pairs.parquet
      - data/spines.parquet
      - data/grasps.parquet
      - data/manual.parquet
      - data/masks
      - qa/rejects.csv
    params:
      - qa
      - diff
      - refine
      - grasps
      - evaluate.max_angle_deg
      - evaluate.min_open
      - evaluate.max_open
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
      - src/autograsp/augment.py
      - data/frames.parquet
      - data/pairs.parquet
      - data/qa.parquet
      - data/grasps.parquet
      - data/manual.parquet
      - data/raw
    params:
      - seed
      - workers
      - augment
    outs:
      - data/augmented

  train:
    cmd: python stages/train.py
    deps:
      - stages/train.py
      - src/autograsp/model
      - data/augmented
    params:
      - seed
      - augment.size
      - augment.crop_px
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

  evaluate:
    cmd: python stages/evaluate.py
    deps:
      - stages/evaluate.py
      - src/autograsp/evaluate.py
      - src/autograsp/validity.py
      - src/autograsp/model
      - models/detector.pt
      - data/augmented
      - data/frames.parquet
      - data/manual.parquet
      - data/raw
    params:
      - evaluate
      - train.labels
      - train.threads
    outs:
      - data/eval
      - reports/figures/predictions.png
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/plots/valid_vs_threshold.csv:
          cache: false
          x: threshold
          y: valid_rate

plots:
  - reports/train/plots/metrics:
      x: step
