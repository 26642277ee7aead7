recipe: mixed-real
overrides:
- seed=1
source: "stop 41 runs of the recipe (its params then: run-params.yaml; lock: run-dvc.lock.yaml), trials completed in stop 42"
