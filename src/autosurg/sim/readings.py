"""What a PSM's encoders report, given its hidden errors (see :mod:`autosurg.sim.errors`).

The robot commands and reads joints in its own ("reading") frame; the physics moves the true
joints. Per joint, with ``c`` the command (the rate-limited set-point) and offset ``o``:

* cable backlash (a play operator of width ``b``): the joint end of the cable follows the
  motor only once the slack is taken up, ``p <- clip(p, c - b/2, c + b/2)``; the physical
  servo target is ``p + o`` (so the true joint lags by up to b/2 against the last motion);
* the encoders sit on the motors, so they read the command side:
  ``reading = q_true - o - (p - c) + noise`` (equal to ``c`` once the joint has settled);
* noise: Gaussian, drawn once per control step (every reading within a step agrees), from
  the world's readings stream (``default_rng([seed, STREAM_READINGS])``).

With no error (profile ``ideal``) the reading is the physical joint and nothing is drawn.
"""

from __future__ import annotations

import numpy as np

from .errors import ArmErrors


class ArmReadings:
    """Encoders, backlash and noise of one arm.

    Parameters
    ----------
    errors : ArmErrors (offsets, backlash widths, noise sigmas)
    q0 : array, shape (6,), the initial command (reading frame)
    """

    def __init__(self, errors: ArmErrors, q0: np.ndarray) -> None:
        self.offsets = np.asarray(errors.joint_offsets, float)
        self.half_play = np.asarray(errors.backlash, float) / 2
        self.sigma = np.asarray(errors.encoder_noise, float)
        self.play = np.asarray(q0, float).copy()
        self.noise = np.zeros(6)
        self._has_play = bool(np.any(self.half_play > 0))
        self._has_noise = bool(np.any(self.sigma > 0))

    def servo_target(self, command: np.ndarray) -> np.ndarray:
        """Physical joint set-point (6,) for ``command`` (6,) in the reading frame; updates the
        backlash state."""
        if self._has_play:
            self.play = np.clip(self.play, command - self.half_play, command + self.half_play)
        else:
            self.play = np.asarray(command, float)
        return self.play + self.offsets

    def sample(self, rng: np.random.Generator) -> None:
        """Draw this control step's reading noise."""
        if self._has_noise:
            self.noise = rng.standard_normal(6) * self.sigma

    def read(self, q_true: np.ndarray, command: np.ndarray) -> np.ndarray:
        """Joint readings (6,) of true joints ``q_true`` (6,) under ``command`` (6,)."""
        return q_true - self.offsets - (self.play - command) + self.noise


__all__ = ["ArmReadings"]
