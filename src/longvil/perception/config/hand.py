"""Thresholds of the hand / occluder model, skin colour, colour constancy (perception/hand*,
segment, colour, hand_model).

Colours are OpenCV HSV of the colour-corrected frame (hue 0–180, saturation and value 0–255);
sizes in analysed pixels (frames downscaled to 480 px on the long side) unless the name says
otherwise.  Each default is the value every regression test was run with; its description says
what it decides and where it came from.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class HandConfig(BaseModel):
    """Thresholds of the hand / occluder model, skin colour, colour constancy (perception/hand*,
    segment, colour, hand_model)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # -- the skin prior (perception/segment.py) ---------------------------------------------
    skin_hue_min: float = Field(
        0.0,
        ge=0,
        le=180,
        description="Lowest hue (OpenCV 0–180) of the skin prior, the seed of the adaptive hand "
        "model: skin is an orange hue (set in ab50ba9 on rendered and real hands).",
    )
    skin_hue_max: float = Field(
        24.0,
        ge=0,
        le=180,
        description="Highest hue of the skin prior (yellow, hue 25, lies above it; ab50ba9).",
    )
    skin_sat_min: float = Field(
        35.0,
        ge=0,
        le=255,
        description="Lowest saturation (0–255) of the skin prior: below it the white table and "
        "its shadows (ab50ba9).",
    )
    skin_sat_max: float = Field(
        175.0,
        ge=0,
        le=255,
        description="Highest saturation of the skin prior: saturated oranges (a carrot, an orange "
        "cube, a walnut drawer) lie above it (ef6f7ad, synthetic regressions).",
    )
    skin_val_min: float = Field(
        70.0,
        ge=0,
        le=255,
        description="Lowest value (brightness, 0–255) of skin: darker pixels are shadow or "
        "sleeve (ab50ba9).",
    )
    sleeve_val_max: float = Field(
        70.0,
        ge=0,
        le=255,
        description="A sleeve is at most this bright (value 0–255): dark pixels connected to the "
        "skin join the occluder (ab50ba9, the real sample's dark sleeve).",
    )
    sleeve_sat_max: float = Field(
        70.0,
        ge=0,
        le=255,
        description="... and at most this saturated (a dark coloured object is no sleeve).",
    )

    # -- the occluder region (perception/hand_model.py) -------------------------------------
    skin_open_px: int = Field(
        1,
        ge=0,
        description="Radius (pixels) of the morphological opening that removes speckle from the "
        "skin and sleeve masks.",
    )
    sleeve_reach_px: int = Field(
        3,
        ge=0,
        description="A dark sleeve component joins the occluder when it comes this close "
        "(pixels) to the skin.",
    )

    # -- the adaptive hand model (perception/hand_model.py) ---------------------------------
    adapt: bool = Field(
        True,
        description="Learn this video's hand colour (from the moving skin-coloured region of a "
        "few frames) and judge hand pixels by it; off: the fixed skin prior alone.",
    )
    learn_frames: int = Field(
        5,
        ge=1,
        description="Analysed frames with the hand in view that the hand's colour is learned "
        "from (a handful: the sample's hand is one tight colour cluster, hue 6–13, "
        "saturation 54–94 after correction, in every frame).",
    )
    learn_spacing_s: float = Field(
        0.5,
        gt=0,
        description="Seconds between two of those frames (different poses and shading).",
    )
    learn_min_area_factor: float = Field(
        2.0,
        gt=0,
        description="A frame is learned from when its skin region is at least this many times "
        "the smallest hand region (the hand well in view, not entering at the frame's edge).",
    )
    motion_level: float = Field(
        20.0,
        ge=0,
        description="A pixel moved when one of its RGB channels differs from the first frame's "
        "by more than this (8-bit levels; the sample's decoded noise is under 8): only moved "
        "skin-coloured pixels are hand samples.",
    )
    min_samples: int = Field(
        400,
        ge=1,
        description="Fewest hand pixels for a learned model; with fewer the prior stays "
        "(source 'prior').",
    )
    hue_bin: int = Field(
        2,
        ge=1,
        description="Width (hue units) of the colour model's histogram bins.",
    )
    sat_bin: int = Field(
        8,
        ge=1,
        description="Height (saturation units) of the colour model's histogram bins.",
    )
    coverage: float = Field(
        0.99,
        gt=0,
        le=1,
        description="The learned hand colour is the densest histogram bins that together hold "
        "this share of the hand samples (a highest-density region; the rest is noise, "
        "carried objects' fringes).",
    )
    grow_bins: int = Field(
        2,
        ge=0,
        description="The learned region is grown by this many bins in hue and saturation "
        "(shading and highlights not seen in the learned frames; 4 hue and 16 saturation units).",
    )
    min_hand_colour_share: float = Field(
        0.5,
        ge=0,
        le=1,
        description="Once the hand's colour is learned, a skin-coloured component (of the skin "
        "prior) is hand only when at least this share of its pixels has the learned hand colour: "
        "the hand's own shading stays hand as before, an orange object apart from it is none "
        "(tests/perception/test_hand_model.py; the rendered put-down-under-the-hand regression "
        "needs the hand's shaded rim kept).",
    )
    object_ratio: float = Field(
        1.0,
        gt=0,
        description="A colour bin is an object's, never hand, where the named objects' pixels "
        "(first frame, normalised histogram) are denser than this many times the hand's.",
    )

    # -- the hand's motion (perception/hand.py, hand_keyframes.py) --------------------------
    stop_radius_share: float = Field(
        0.025,
        gt=0,
        description="The hand stands still while its lowest point stays within this share of "
        "the frame's long side (12 px at 480) of where it stands (6d19898: an object put down "
        "and picked up again under the hand).",
    )
    pull_tolerance: float = Field(
        0.4,
        ge=0,
        description="The hand's pull (push) of the drawer's tray is a move this close to the "
        "tray's travel (share of the travel; 6d19898, the rendered drawer regressions).",
    )
    dwell_min_gap_s: float = Field(
        0.25,
        ge=0,
        description="Two dwells (minima of the hand's smoothed speed) are at least this many "
        "seconds apart; of closer ones the slower stays (ab50ba9).",
    )
    dwell_sigma_s: float = Field(
        0.1,
        gt=0,
        description="Gaussian smoothing (seconds) of the hand's speed before its minima are "
        "dwells (ab50ba9; the keyframes' speed plot uses the same, 7bf62cd).",
    )
    dwell_speed_percentile: float = Field(
        40.0,
        ge=0,
        le=100,
        description="A dwell's smoothed speed lies below this percentile of the speed while the "
        "hand is in view (ab50ba9).",
    )

    # -- colour constancy (perception/colour.py) --------------------------------------------
    clipped_level: int = Field(
        250,
        ge=1,
        le=255,
        description="A channel at or above this 8-bit level may be clipped and says nothing "
        "about the light (ec0ec85).",
    )
    dark_level: float = Field(
        40.0,
        ge=0,
        description="Darker pixels (8-bit channel mean) are too noisy and shaded to measure the "
        "light by (ec0ec85).",
    )
    chroma_outlier: float = Field(
        0.04,
        gt=0,
        description="Table pixels whose chromaticity (r, g, b summing to 1) lies further than "
        "this from the table's median are objects or shadow fringes: on the real sample's first "
        "frame 99 % of the lit table lies within 0.006, its purple prism 0.13 and its red "
        "cylinder 0.24 away (ec0ec85).",
    )
    min_reference_share: float = Field(
        0.02,
        ge=0,
        le=1,
        description="Fewest reference pixels, as a share of the frame, for the table to be the "
        "white patch (the sample's table is 95 % of its frame, half of it lit); else grey "
        "world (ec0ec85).",
    )
    min_reference_px: int = Field(
        50,
        ge=1,
        description="... and never fewer than this many pixels (a thumbnail-sized frame).",
    )
    max_gain: float = Field(
        1.6,
        ge=1,
        description="Largest correction gain on one channel (its inverse the smallest): beyond "
        "it the reference is a coloured table, not a white one under coloured light (tungsten "
        "against daylight is about ×1.5 on blue; ec0ec85).",
    )
    min_correction: float = Field(
        0.01,
        ge=0,
        description="A correction whose largest gain departs from 1 by less than this is not "
        "applied: a video without a cast is analysed exactly as shot (ec0ec85).",
    )


__all__ = ["HandConfig"]
