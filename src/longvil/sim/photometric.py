"""Photometric variation of a rendered video: the camera's white balance, the colour temperature
of the lights, the exposure and the camera's gamma (``longvil synth --photometric``).

Real cameras differ in exactly these: one white-balances a lab table bluish, another warm; a
room is lit by 3500 K bulbs or by 6500 K daylight; auto-exposure lands a third of a stop off;
tone curves differ.  Drawn per ``complex`` video (``clean`` stays clean):

- **white balance**: a gain per channel (R, G, B), each uniform in ±:data:`WB_RANGE`, applied
  to the encoded values — the same gains the acceptance tests put on the real sample;
- **light colour temperature**: uniform in :data:`KELVIN_RANGE`, the lights' RGB from the
  Planckian locus (normalised to a maximum of 1) — it tints what the light falls on, not what
  the ambient term lights, as a lamp does beside a window;
- **exposure**: a factor uniform in ±:data:`EXPOSURE_RANGE`, applied in linear light (the
  encoded values are decoded with the sRGB-like power :data:`ENCODING_GAMMA` and re-encoded);
- **camera gamma**: the encoded values raised to a power, log-uniform in :data:`GAMMA_RANGE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Vec3 = tuple[float, float, float]

#: white balance: each channel's gain is drawn from 1 ± this (the issue asks for at least ±20 %)
WB_RANGE = 0.2
#: colour temperature of the lights (K): warm bulbs to overcast daylight
KELVIN_RANGE = (3500.0, 7500.0)
#: the colour temperature whose light is taken as white (D65, the renders' clean light)
WHITE_KELVIN = 6500.0
#: exposure: a factor of 1 ± this in linear light
EXPOSURE_RANGE = 0.3
#: camera gamma exponent on the encoded values (log-uniform between these)
GAMMA_RANGE = (0.8, 1.25)
#: the power that maps encoded values to linear light (sRGB's overall exponent)
ENCODING_GAMMA = 2.2


def kelvin_rgb(kelvin: float) -> Vec3:
    """The RGB of a black body at ``kelvin`` (Tanner Helland's fit to the Planckian locus,
    1000–40000 K), relative to :data:`WHITE_KELVIN` and normalised to a maximum of 1."""

    def raw(k: float) -> NDArray[np.float64]:
        t = k / 100.0
        r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
        g = (
            99.4708025861 * math.log(t) - 161.1195681661
            if t <= 66
            else 288.1221695283 * (t - 60) ** -0.0755148492
        )
        if t >= 66:
            b = 255.0
        elif t <= 19:
            b = 0.0
        else:
            b = 138.5177312231 * math.log(t - 10) - 305.0447927307
        return np.clip(np.array([r, g, b]), 1.0, 255.0)

    rel = raw(kelvin) / raw(WHITE_KELVIN)
    rel /= rel.max()
    return (float(rel[0]), float(rel[1]), float(rel[2]))


@dataclass(frozen=True)
class Photometric:
    """One video's photometric condition (the identity by default)."""

    white_balance: Vec3 = (1.0, 1.0, 1.0)
    kelvin: float = WHITE_KELVIN
    exposure: float = 1.0
    gamma: float = 1.0

    @property
    def identity(self) -> bool:
        return self == Photometric()

    def light_color(self, base: Vec3) -> Vec3:
        """``base`` (a light's colour) at this colour temperature."""
        k = kelvin_rgb(self.kelvin)
        r, g, b = (base[i] * k[i] for i in range(3))
        return (r, g, b)

    def lut(self) -> NDArray[np.uint8]:
        """A (1, 256, 3) lookup table: encoded value → this camera's encoded value."""
        x = np.arange(256, dtype=np.float64) / 255.0
        lin = x**ENCODING_GAMMA * self.exposure
        enc = np.clip(lin, 0.0, 1.0) ** (1.0 / ENCODING_GAMMA)
        enc = enc**self.gamma
        cols = [np.clip(enc * g * 255.0, 0, 255) for g in self.white_balance]
        out: NDArray[np.uint8] = np.round(np.stack(cols, axis=1)).astype(np.uint8)
        return out.reshape(1, 256, 3)

    def apply(self, img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """``img`` as this camera records it (``img`` itself when the condition is the identity)."""
        if self.identity:
            return img
        import cv2

        return np.asarray(cv2.LUT(np.ascontiguousarray(img), self.lut()), dtype=np.uint8)

    def describe(self) -> dict[str, Any]:
        return {
            "white_balance": [round(g, 4) for g in self.white_balance],
            "kelvin": round(self.kelvin, 1),
            "exposure": round(self.exposure, 4),
            "gamma": round(self.gamma, 4),
        }


def sample_photometric(rng: np.random.Generator) -> Photometric:
    """A random camera and light (see the module docstring for the ranges)."""
    wb = rng.uniform(1.0 - WB_RANGE, 1.0 + WB_RANGE, 3)
    kelvin = float(rng.uniform(*KELVIN_RANGE))
    exposure = float(rng.uniform(1.0 - EXPOSURE_RANGE, 1.0 + EXPOSURE_RANGE))
    lo, hi = (math.log(g) for g in GAMMA_RANGE)
    gamma = float(math.exp(rng.uniform(lo, hi)))
    return Photometric((float(wb[0]), float(wb[1]), float(wb[2])), kelvin, exposure, gamma)
