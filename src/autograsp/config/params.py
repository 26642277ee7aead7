"""The whole of ``params.yaml``: :class:`Params` (every block) and :func:`load_params`, which checks it all.

Every stage loads and checks the whole file (a typo in any block stops any stage with the key named), so
this module imports every block's module. That check cannot change a stage's outputs: a block the stage
does not read is either valid or stops it. So a stage's code deps in dvc.yaml list this module, core and
the modules of the blocks it reads (its ``params:``) or imports, not every block's module: adding a key
to ``trials`` does not make ``simulate`` stale (tests/test_dvc_deps.py states and checks this rule).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from autograsp.config.augment import AugmentParams
from autograsp.config.core import Block, ParamsError
from autograsp.config.evaluate import EvaluateParams
from autograsp.config.finetune import FinetuneParams
from autograsp.config.inference import InferenceParams
from autograsp.config.ingest import IngestParams
from autograsp.config.label import DiffParams, GraspParams, RefineParams
from autograsp.config.model import ModelParams, TrainParams, default_profiles
from autograsp.config.qa import QAParams
from autograsp.config.sim import SimParams
from autograsp.config.trials import TrialsParams
from autograsp.config.validity import ValidityParams


@dataclass(frozen=True)
class Params(Block):
    """The whole of params.yaml."""

    seed: int = 0
    workers: int = 2
    sim: SimParams = field(default_factory=SimParams)
    ingest: IngestParams = field(default_factory=IngestParams)
    diff: DiffParams = field(default_factory=DiffParams)
    refine: RefineParams = field(default_factory=RefineParams)
    grasps: GraspParams = field(default_factory=GraspParams)
    qa: QAParams = field(default_factory=QAParams)
    validity: ValidityParams = field(default_factory=ValidityParams)
    augment: AugmentParams = field(default_factory=AugmentParams)
    model: ModelParams = field(default_factory=ModelParams)
    train: TrainParams = field(default_factory=TrainParams)
    profiles: dict[str, dict] = field(default_factory=default_profiles)
    finetune: FinetuneParams = field(default_factory=FinetuneParams)
    inference: InferenceParams = field(default_factory=InferenceParams)
    evaluate: EvaluateParams = field(default_factory=EvaluateParams)
    trials: TrialsParams = field(default_factory=TrialsParams)

    def validate(self) -> None:
        if self.train.profile not in self.profiles:
            raise ValueError(
                f"train.profile {self.train.profile!r} is not one of the profiles ({', '.join(self.profiles)})"
            )
        for name, prof in self.profiles.items():
            for k in prof:
                if k not in ModelParams.__dataclass_fields__ and k not in TrainParams.__dataclass_fields__:
                    raise ValueError(f"profiles.{name}.{k}: not a model.* or train.* key")

    def effective_model_train(self) -> tuple[ModelParams, TrainParams]:
        """model.* and train.* with the chosen profile's keys laid over them (checked like params.yaml)."""
        prof = self.profiles[self.train.profile]
        m = ModelParams.from_dict(
            {**self.model.to_dict(), **{k: v for k, v in prof.items() if k in ModelParams.__dataclass_fields__}}
        )
        t = TrainParams.from_dict(
            {**self.train.to_dict(), **{k: v for k, v in prof.items() if k in TrainParams.__dataclass_fields__}}
        )
        return m, t


def load_params(path="params.yaml", overrides=()) -> Params:
    """Read and check a params.yaml (ParamsError names the file and the key), with ``block.key=value``
    ``overrides`` laid over it as ``dvc exp run -S`` does (values read as YAML; the key must exist)."""
    path = Path(path)
    try:
        d = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ParamsError(f"{path}: not valid YAML ({e})") from e
    for item in overrides:
        key, sep, val = item.partition("=")
        *keys, last = key.split(".")
        node = d
        for k in keys:
            node = node.get(k) if isinstance(node, dict) else None
        if not sep or not isinstance(node, dict) or last not in node:
            raise ParamsError(f"{path}: override {item!r}: not an existing params key written key.path=value")
        node[last] = yaml.safe_load(val)
    try:
        return Params.from_dict(d)
    except ParamsError as e:
        raise ParamsError(f"{path}: {e}") from e
