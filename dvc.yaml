stages:
  simulate:
    cmd: python stages/simulate.py
    deps:
      - stages/simulate.py
      - src/autograsp/sim
    params:
      - seed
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
