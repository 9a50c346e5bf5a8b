"""The shared vocabulary: arms, colours, peg names.

Notation (the paper's ASP vocabulary, kept verbatim in Python):

* arms are ``"psm1"`` and ``"psm2"``;
* ring colours are ``red green blue yellow``;
* pegs are named by colour; the four grey pegs are told apart by an index,
  ``grey1`` .. ``grey4`` (one ASP constant each; ``is_grey(name)`` recognises them).
"""

from __future__ import annotations

ARMS: tuple[str, ...] = ("psm1", "psm2")
RING_COLOURS: tuple[str, ...] = ("red", "green", "blue", "yellow")
GREY_PEGS: tuple[str, ...] = ("grey1", "grey2", "grey3", "grey4")
PEG_NAMES: tuple[str, ...] = RING_COLOURS + GREY_PEGS
SIDES: tuple[str, ...] = ("left", "right")

#: RGB in [0, 1] used by the simulator and by colour segmentation as the nominal hue.
COLOUR_RGB: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.10, 0.10),
    "green": (0.10, 0.70, 0.20),
    "blue": (0.10, 0.25, 0.85),
    "yellow": (0.90, 0.80, 0.10),
    "grey": (0.55, 0.55, 0.55),
}


def is_grey(peg: str) -> bool:
    """True for the grey pegs ``grey1`` .. ``grey4``."""
    return peg in GREY_PEGS


def other_arm(arm: str) -> str:
    """The arm that is not ``arm``."""
    if arm not in ARMS:
        raise ValueError(f"Expected an arm in {ARMS}, got {arm!r}.")
    return ARMS[1] if arm == ARMS[0] else ARMS[0]
