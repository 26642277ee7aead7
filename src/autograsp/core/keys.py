"""Keys of frames and pairs: built and parsed here only.

- frame key ``"<split>/<sequence>/<frame:04d>"``: one RGB-D frame of a recording.
- pair id ``"<split>/<sequence>/<frame_before:04d>"``: the pair (frame_before, frame_before + 1), named by
  the frame *before* the removal, which is the frame its labels belong to. A pair id is therefore also the
  frame key of the labelled frame.

>>> frame_key("train", "pile00", 3)
'train/pile00/0003'
>>> parse_key("test/seq-a/0012")
('test', 'seq-a', 12)
"""

from __future__ import annotations


def frame_key(split: str, sequence: str, frame: int) -> str:
    """The key of one frame (also the id of the pair whose frame before the removal it is)."""
    return f"{split}/{sequence}/{int(frame):04d}"


pair_id = frame_key


def parse_key(key: str) -> tuple[str, str, int]:
    """``"<split>/<sequence>/<NNNN>"`` -> (split, sequence, frame). ValueError naming the key otherwise."""
    parts = str(key).split("/")
    if len(parts) != 3 or not parts[2].isdigit():
        raise ValueError(f"{key!r}: not a frame key or pair id of the form <split>/<sequence>/<NNNN>")
    return parts[0], parts[1], int(parts[2])


def keys_of(df, frame_col: str = "frame") -> list[str]:
    """Frame keys of the rows of a table with columns split, sequence and ``frame_col``."""
    return [frame_key(s, q, f) for s, q, f in zip(df["split"], df["sequence"], df[frame_col])]
