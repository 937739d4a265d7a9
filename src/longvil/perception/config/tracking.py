"""Thresholds of the object tracker (perception/tracking/).

Each field says what it decides and what it was set from.  "Origin not recorded" means the number
came with the first footprint tracker (commit ab50ba9, "work in progress") and no later commit,
test or results page records the measurement behind it; the regression tests named elsewhere are
``tests/perception/test_perception_rules.py`` (rendered level-3 videos of ``longvil synth``) and
the real LongVILBench sample (``tests/perception/test_vision_backend.py``), which every default
here passes.  A length "in √area" is a multiple of the square root of the silhouette's area in
pixels (its typical width), so it scales with the picture.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _ArrivalFields(BaseModel):
    """When an object counts as put down, and which waiting object an arrival is."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # -- arrivals: when a new blob of a colour counts as an object put down ------------------
    arrival_above_table_fraction: float = Field(
        0.5,
        ge=0,
        le=1,
        description=(
            "A blob more than this share of which lies above the table's far edge (the edge's "
            "row in each column of the first frame) is no arrival: objects are put down on the "
            "table, and what stands still up there is the arm or the background (seed 5252's "
            "level3_14_blockmanipulation_1, complex: the forearm's orange at the frame's top "
            "edge, two thirds of it above the table, 'rested' 0.96 m behind the table's centre)."
        ),
    )
    confirm_s: float = Field(
        0.2,
        gt=0,
        description=(
            "Seconds a new blob must stay still, clear of the hand, to count as an arrival (also "
            "how long the drawer's tray must read one level to be at rest).  Origin not recorded."
        ),
    )
    confirm_min_frames: int = Field(
        2, ge=1, description="The least number of analysed frames ``confirm_s`` may round to."
    )
    arrival_min_visible_fraction: float = Field(
        0.12,
        gt=0,
        description=(
            "The least of an object (fraction of its learned silhouette area) that shows it "
            "arrived; also the smallest arrival/silhouette area ratio a waiting object accepts. "
            "Behind the box's wall only a sliver of a lying vegetable can be seen (seed 777 "
            "level-3 videos)."
        ),
    )
    arrival_max_area_ratio: float = Field(
        3.0,
        gt=0,
        description=(
            "The largest arrival/silhouette area ratio a waiting object accepts: a bigger blob of "
            "its colour is something else (or two objects merged).  Origin not recorded; issue 16 "
            "found a purple prism's put-down rejected by it under a cool cast (colour model "
            "learned from a fragment)."
        ),
    )
    arrival_min_area_px: int = Field(
        8,
        ge=1,
        description=(
            "Blobs smaller than this (analysed pixels) are never arrivals.  Origin not recorded."
        ),
    )
    arrival_default_area_px: float = Field(
        40.0,
        gt=0,
        description=(
            "The silhouette area (analysed pixels) assumed for a waiting object never seen, when "
            "sizing the smallest arrival.  Origin not recorded."
        ),
    )
    arrival_settle_radius_ratio: float = Field(
        0.5,
        gt=0,
        description=(
            "An arrival dates from the first frame since which its centre stayed within this many "
            "√area of where it is now (the hand's partial occlusion moves a silhouette's centre a "
            "little).  Origin not recorded."
        ),
    )
    still_shift_min_px: float = Field(
        2.5,
        gt=0,
        description=(
            "A candidate is still while its centre stays within max(this, still_shift_ratio √area) "
            "analysed pixels of where it first stood.  Origin not recorded."
        ),
    )
    still_shift_ratio: float = Field(
        0.15,
        gt=0,
        description="A still candidate's centre may move this many √area (or ``still_shift_min_px``, whichever is more).  Origin not recorded.",
    )
    still_area_ratio_min: float = Field(
        0.65,
        gt=0,
        description=(
            "A still candidate keeps at least this fraction of the area it first had.  Origin not "
            "recorded."
        ),
    )
    still_area_ratio_max: float = Field(
        1.5,
        gt=0,
        description=(
            "A still candidate keeps at most this multiple of the area it first had.  Origin not "
            "recorded."
        ),
    )
    match_min_px: float = Field(
        3.0,
        gt=0,
        description=(
            "A blob is the same candidate as one of the last frame when their centres are within "
            "max(this, match_ratio √area) analysed pixels.  Origin not recorded."
        ),
    )
    match_ratio: float = Field(
        0.6,
        gt=0,
        description="A blob matches a candidate of the last frame within this many √area of it (or ``match_min_px``, whichever is more).  Origin not recorded.",
    )
    candidate_history_frames: int = Field(
        200,
        ge=1,
        description=(
            "Analysed frames of a candidate's centre kept to date its arrival (about 13 s at 15 "
            "analysed frames per second).  Origin not recorded."
        ),
    )
    flicker_keep_s: float = Field(
        0.25,
        gt=0,
        description=(
            "A candidate not seen for up to this long (at least ``flicker_keep_min_frames``) is "
            "kept: a flicker of the colour mask is not a pick-up.  Origin not recorded."
        ),
    )
    flicker_keep_min_frames: int = Field(
        2,
        ge=1,
        description="The least number of analysed frames an unseen candidate is kept (see ``flicker_keep_s``).",
    )
    long_still_s: float = Field(
        1.0,
        gt=0,
        description=(
            "A candidate still this long under the hand was put down there, even if the hand never "
            "left it: gone again, it was taken again (put_down_under_the_hand_clean.mp4, seed 3030 "
            "level3_16_vegetablesorting_1)."
        ),
    )
    carried_off_ratio: float = Field(
        0.6,
        gt=0,
        description=(
            "A put-down candidate (still for ``long_still_s``) that shows up more than this many "
            "√area from where it stood is being carried off.  Origin not recorded."
        ),
    )
    parked_missing_s: float = Field(
        1.5,
        gt=0,
        description=(
            "A put-down candidate out of sight this long was carried off (not just hidden under "
            "the hand).  Origin not recorded."
        ),
    )

    # -- claims: which waiting object of a colour an arrival belongs to ---------------------
    claim_recency_per_s: float = Field(
        0.05,
        gt=0,
        description=(
            "Score per second since an object left its place: of objects of one colour, the one "
            "that left most recently gets the arrival.  Origin not recorded."
        ),
    )
    claim_in_tray_bonus: float = Field(
        1.0,
        gt=0,
        description=(
            "Score taken off an object hidden in the drawer for an arrival inside the open tray's "
            "box (it rode the drawer out).  Origin not recorded."
        ),
    )
    claim_hidden_penalty: float = Field(
        3.0,
        gt=0,
        description=(
            "Score added for an object hidden in the drawer when the arrival is outside the tray. "
            "Origin not recorded."
        ),
    )
    min_carry_s: float = Field(
        0.4,
        gt=0,
        description=(
            "The least time (s) between the hand taking an object from its place and putting it "
            "down elsewhere: an arrival seen sooner after (or before) is another object of its "
            "colour (same_colour_handed_back_to_back_clean.mp4, seed 2027 "
            "level3_18_vegetablesorting_1, commit e68221f)."
        ),
    )
    retake_mate_s: float = Field(
        1.0,
        gt=0,
        description=(
            "An object judged taken again under the hand within this long of another of its colour "
            "leaving its place, and seen again where it was put, was never taken "
            "(same_colour_handed_back_to_back_clean.mp4, commit e68221f)."
        ),
    )
    retake_min_box_iou: float = Field(
        0.5,
        gt=0,
        description=(
            "... 'seen again where it was put': the arrival's box overlaps the put-down's box by "
            "at least this intersection over union (commit e68221f)."
        ),
    )


class _RestingFields(BaseModel):
    """When a resting object is present, touched or gone."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # -- resting objects: present, touched, gone -------------------------------------------
    hand_reach_m: float = Field(
        0.10,
        gt=0,
        description=(
            "How far (m on the table) from its lowest point the hand reaches: what the occluder "
            "covers beyond is forearm, which does not hold what it lies beside.  Origin not "
            "recorded."
        ),
    )
    touch_min_fraction: float = Field(
        0.03,
        gt=0,
        description=(
            "A resting object is touched when at least this fraction of its footprint is under the "
            "hand region.  Origin not recorded."
        ),
    )
    judge_min_visible_fraction: float = Field(
        0.6,
        gt=0,
        description=(
            "A footprint is judged (present/empty) only while at least this fraction of it is not "
            "covered by the hand or another object.  Origin not recorded."
        ),
    )
    present_match_fraction: float = Field(
        0.55,
        gt=0,
        description=(
            "Fraction of a footprint's visible pixels that must keep the object's colour for its "
            "silhouette to be refreshed (followed for camera drift).  Origin not recorded."
        ),
    )
    absent_match_fraction: float = Field(
        0.25,
        gt=0,
        description=(
            "A footprint whose visible pixels keep less than this fraction of the object's colour "
            "(and are at least ``bare_min_fraction`` bare) is empty.  Origin not recorded."
        ),
    )
    bare_min_fraction: float = Field(
        0.5,
        gt=0,
        description=(
            "The least fraction of a footprint's visible pixels that must look like bare table for "
            "it to be empty (or, with a quarter to a half of its colour left and the hand gone, "
            "looked at for a put-down nearby: moved_nearby_complex.mp4, commit e68221f)."
        ),
    )
    absent_frames: int = Field(
        2,
        ge=1,
        description=(
            "Consecutive analysed frames a footprint must be empty for its object to have left. "
            "Origin not recorded."
        ),
    )
    bare_max_saturation: float = Field(
        70.0,
        gt=0,
        description=(
            "Bare table (what an empty place looks like) has HSV saturation (8-bit) below this. "
            "Origin not recorded."
        ),
    )
    bare_min_value_fraction: float = Field(
        0.35,
        gt=0,
        description=(
            "... and a brightness above this fraction of the table's median (a shadow on the table "
            "is still bare).  Origin not recorded."
        ),
    )
    table_value_default: float = Field(
        180.0,
        gt=0,
        description=(
            "The table's brightness (8-bit HSV value) assumed when the first frame shows no table. "
            "Origin not recorded."
        ),
    )
    refresh_pad_min_px: int = Field(
        4,
        ge=1,
        description=(
            "A footprint is followed (camera drift) within a window of max(this, half its size) "
            "analysed pixels around it.  Origin not recorded."
        ),
    )
    refresh_area_ratio_min: float = Field(
        0.75,
        gt=0,
        description=(
            "A refreshed silhouette keeps at least this fraction of the footprint's area.  Origin "
            "not recorded."
        ),
    )
    refresh_area_ratio_max: float = Field(
        1.33,
        gt=0,
        description=(
            "A refreshed silhouette keeps at most this multiple of the footprint's area.  Origin "
            "not recorded."
        ),
    )
    moved_shift_ratio: float = Field(
        0.45,
        gt=0,
        description=(
            "How far (in √area) an object's silhouette, next to its place, must have shifted since "
            "the hand touched it to be a move: put down so near that the places overlap "
            "(moved_nearby_complex.mp4, seed 7373 level3_10_blockmanipulation_1, commit e68221f)."
        ),
    )
    unclutter_area_fraction: float = Field(
        0.75,
        gt=0,
        description=(
            "When an object leaves, unexplained blobs of its colour learned as clutter since the "
            "start, at least this fraction of its area (the clutter mask is dilated) and away from "
            "the others of its colour, are clutter no more "
            "(same_colour_handed_back_to_back_clean.mp4, commit e68221f)."
        ),
    )
    adjoin_pad_ratio: float = Field(
        0.5,
        gt=0,
        description=(
            "A blob adjoins another object of its colour when its box reaches within this many "
            "√area of that object's box (such clutter stays clutter).  Commit e68221f."
        ),
    )


class _OccluderFields(BaseModel):
    """The occluder and clutter masks, the colour groups and the drawer."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # -- clutter and occluder ---------------------------------------------------------------
    clutter_refresh_s: float = Field(
        0.5,
        gt=0,
        description=(
            "While nothing of a colour is away, what of it no footprint explains is learned as "
            "clutter every this many seconds, and kept only if seen at both of two such times (a "
            "vegetable's green stem next to the green block).  Origin not recorded."
        ),
    )
    clutter_hand_margin_px: int = Field(
        6, ge=1, description="Clutter is learned only this far (analysed pixels) from the occluder."
    )
    clutter_dilate_px: int = Field(
        3,
        ge=1,
        description=(
            "Learned clutter is grown by this many analysed pixels.  Origin not recorded."
        ),
    )
    speck_open_px: int = Field(
        1,
        ge=0,
        description=(
            "Radius (analysed pixels) of the morphological opening that removes specks from a "
            "colour's unexplained pixels before they are clutter or candidates.  Origin not "
            "recorded."
        ),
    )
    explained_margin_px: int = Field(
        2,
        ge=0,
        description=(
            "The present footprints of a colour explain its pixels up to this far (analysed "
            "pixels) around them.  Origin not recorded."
        ),
    )
    clutter_first_margin_px: int = Field(
        2,
        ge=0,
        description=(
            "The clutter first learned (at the start) is grown by this many analysed pixels "
            "before what appears since is compared with it.  Commit e68221f."
        ),
    )
    hand_contact_margin_px: int = Field(
        1,
        ge=0,
        description=(
            "A candidate touches the hand when it overlaps the hand region grown by this many "
            "analysed pixels (a touched candidate is not yet an arrival).  Origin not recorded."
        ),
    )
    in_hand_margin_px: int = Field(
        2,
        ge=0,
        description=(
            "A refreshed silhouette within this many analysed pixels of the hand is still in "
            "the hand and not taken as the footprint.  Origin not recorded."
        ),
    )
    background_margin_px: int = Field(
        2,
        ge=0,
        description=(
            "Skin- and sleeve-coloured background of the first frame, grown by this many "
            "analysed pixels, is never the occluder.  Origin not recorded."
        ),
    )
    min_hand_area_px: int = Field(
        60,
        ge=1,
        description=(
            "The occluder's smallest skin blob (analysed pixels), or one "
            "``min_hand_area_share``-th of the frame if larger.  Origin not recorded."
        ),
    )
    min_hand_area_share: int = Field(
        500,
        ge=1,
        description="The occluder's smallest skin blob is at least the analysed frame's area divided by this (see ``min_hand_area_px``).  Origin not recorded.",
    )
    occluder_dilate_min_px: int = Field(
        2,
        ge=1,
        description=(
            "The occluder is grown by max(this, frame width / ``occluder_dilate_width_share``) "
            "analysed pixels.  Origin not recorded."
        ),
    )
    occluder_dilate_width_share: int = Field(
        120,
        ge=1,
        description="The occluder grows by at least the analysed frame's width divided by this (see ``occluder_dilate_min_px``).  Origin not recorded.",
    )
    tip_band_px: int = Field(
        6,
        ge=1,
        description=(
            "The hand's tip is the mean of its lowest this-many rows (analysed pixels).  Origin "
            "not recorded."
        ),
    )

    # -- colour groups ----------------------------------------------------------------------
    label_value_spread_min: float = Field(
        30.0,
        gt=0,
        description=(
            "A pixel's brightness distance to a colour group is scaled by max(this, "
            "``label_value_spread_fraction`` × the group's brightness) (8-bit).  Origin not "
            "recorded."
        ),
    )
    label_value_spread_fraction: float = Field(
        0.35,
        gt=0,
        description="The brightness spread of a colour group as a fraction of its median brightness (see ``label_value_spread_min``).  Origin not recorded.",
    )
    label_value_weight: float = Field(
        0.6,
        gt=0,
        description=(
            "Weight of the scaled brightness distance beside the hue distance when a pixel "
            "admitted by several colour groups goes to the nearest.  Origin not recorded."
        ),
    )
    grow_pad_min_px: int = Field(
        3,
        ge=1,
        description=(
            "At the start a detected footprint grows into connected pixels of its learned colour "
            "within max(this, a third of its size) analysed pixels.  Origin not recorded."
        ),
    )
    grow_pad_share: int = Field(
        3,
        ge=1,
        description="A footprint grows at the start within its width (height) divided by this (see ``grow_pad_min_px``).  Origin not recorded.",
    )
    grow_max_area_ratio: float = Field(
        2.0,
        gt=0,
        description=(
            "A grown footprint more than this multiple of the detected one is rejected (it ran "
            "into something else).  Origin not recorded."
        ),
    )

    # -- the drawer -------------------------------------------------------------------------
    drawer_inset_share: int = Field(
        8,
        ge=1,
        description=(
            "The tray is read in the drawer's columns less one this-th of its width on each side. "
            "Origin not recorded."
        ),
    )
    drawer_carcass_share: int = Field(
        4,
        ge=1,
        description=(
            "The top this-th of the drawer's first silhouette is its carcass (open or closed); "
            "only drawer colour joined to it is the tray (drawer_untouched_complex.mp4, seed 777 "
            "level3_18_tabletopcleanup_1, commit 144b441)."
        ),
    )
    drawer_open_aspect_ratio: float = Field(
        0.85,
        gt=0,
        description=(
            "The drawer is open at the start when its silhouette's aspect, relative to the closed "
            "unit's expected image aspect, is below this (an open one shows the tray below it). "
            "Origin not recorded."
        ),
    )
    tray_min_visible_fraction: float = Field(
        0.4,
        gt=0,
        description=(
            "A tray reading needs at least this fraction of the drawer's columns free of the "
            "occluder.  Origin not recorded."
        ),
    )
    tray_still_px: float = Field(
        2.0,
        gt=0,
        description=(
            "Tray readings within this many analysed pixels of the run's median are one level. "
            "Origin not recorded."
        ),
    )
    tray_min_travel_px: float = Field(
        4.0,
        gt=0,
        description=(
            "The tray has opened or closed when its level moves by more than max(this, "
            "``tray_travel_fraction`` × the drawer's height) analysed pixels.  Origin not "
            "recorded."
        ),
    )
    tray_travel_fraction: float = Field(
        0.22,
        gt=0,
        description="The tray's least travel for an open or close as a fraction of the drawer's height in the picture (see ``tray_min_travel_px``).  Origin not recorded.",
    )
    tray_ride_margin_strides: int = Field(
        2,
        ge=0,
        description=(
            "An object that left its place in the tray within this many analysed frames of a close "
            "is hidden in it, not taken.  Origin not recorded."
        ),
    )


# The fields are declared in three themed groups, each a class of its own (a class stays under
# 400 lines); the bases are listed last group first, so the fields keep their declared order
# (pydantic collects them along the reversed MRO).
class TrackingConfig(_OccluderFields, _RestingFields, _ArrivalFields):
    """Thresholds of the object tracker (perception/tracking/)."""

    model_config = ConfigDict(extra="forbid", frozen=True)


__all__ = ["TrackingConfig"]
