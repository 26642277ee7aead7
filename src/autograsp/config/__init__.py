"""Typed parameters: one frozen dataclass per block of ``params.yaml``, the one source of defaults.

``Params.from_dict(yaml.safe_load(...))`` (or :func:`load_params`) checks every key: an unknown key, a
missing one, a value of the wrong type or an enum value not in its choices raises :class:`ParamsError`
naming the key (``qa.max_area_share: unknown key``). Library functions take these objects, never dicts
with fallbacks, and ``params.yaml`` equals the defaults written here key for key (a test checks it), so
a function called without params (the CLI, tests) computes exactly what the pipeline computes.

Units are in the field names (``_px``, ``_m``, ``_deg``, ``_share``) or in the comment beside them.

One module per group of blocks, so that a stage's code deps in dvc.yaml follow the blocks it reads (a new
``sim`` key does not make ``train`` stale): :mod:`~autograsp.config.core` (the checker),
:mod:`~autograsp.config.params` (the whole file), and ``sim``, ``sensor``, ``heap``, ``mixed``, ``domain``, ``ingest``,
``label``, ``qa``, ``validity``, ``augment``, ``model``, ``finetune``, ``evaluate``, ``trials``.
``from autograsp.config import X`` works for every name below and imports only X's module (PEP 562),
which is what tests/test_dvc_deps.py's import walk assumes when it resolves such an import.
"""

from __future__ import annotations

import importlib

# module -> the names it gives ``autograsp.config`` (read by tests/test_dvc_deps.py's walk; keep literal)
EXPORTS = {
    "core": ("ParamsError", "Block", "from_dict", "to_dict"),
    "params": ("Params", "load_params"),
    "sensor": ("D435Params", "ToFParams", "Normalised8Params", "RGBDriftParams"),
    "heap": ("HeapParams",),
    "mixed": ("MixedParams",),
    "domain": ("DomainParams",),
    "sim": ("FaultParams", "SimParams"),
    "ingest": ("IngestParams",),
    "label": ("DiffParams", "RefineParams", "GraspParams"),
    "qa": ("QAParams",),
    "validity": ("ValidityParams",),
    "augment": ("AugmentParams",),
    "model": ("ModelParams", "TrainParams", "default_profiles"),
    "finetune": ("FinetuneParams",),
    "inference": ("InferenceParams",),
    "evaluate": ("EvaluateParams",),
    "trials": ("GripperParams", "TrialsParams"),
}
_WHERE = {name: mod for mod, names in EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
