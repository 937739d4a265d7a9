"""Thresholds of object detection, appearance, the table plane, events and placements
(perception/detect, objects, table, events, relations, analysis, backend).

Each field's unit is in its name (``_px`` analysed-frame pixels, ``_m`` metres on the table
plane, ``_s`` seconds of video, ``_deg`` degrees; ``_hsv`` OpenCV HSV units — hue 0–180,
saturation and value 0–255) or in its description, which also says what the number decides and
the measurement it was set from.  The defaults are the values every regression test in
``tests/perception/`` was run with.  A description that names no commit or measurement is a
value from the backend's first version (commit ab50ba9), set by hand on the development videos
with no measurement recorded; the regression tests hold it.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Group(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AppearanceConfig(_Group):
    """Colour priors from names and what :func:`perception.objects.learn` keeps of the pixels."""

    prior_hue_hsv: dict[str, float] = Field(
        default_factory=lambda: {
            "red": 179.0,
            "orange": 12.0,
            "brown": 14.0,
            "yellow": 25.0,
            "green": 50.0,
            "blue": 110.0,
            "purple": 141.0,
            "pink": 165.0,
        },
        description="OpenCV hue (0–180) of each chromatic colour word: the starting colour model "
        "of an object named with it (the rendered LongVILBench colours and the real sample's "
        "blocks).",
    )
    prior_hue_tol_hsv: float = Field(
        10.0, description="Hue distance accepted around a prior hue, before anything is learned."
    )
    prior_sat_min_hsv: float = Field(
        90.0, description="Least saturation of a chromatic object's pixels before learning."
    )
    prior_val_min_hsv: float = Field(
        60.0, description="Least value (brightness) of an object's pixels before learning."
    )
    prior_val_min_dark_hsv: float = Field(
        25.0, description="The same for dark colours (brown, black: the drawer's walnut stain)."
    )
    prior_val_max_dark_hsv: float = Field(
        170.0, description="Greatest value of a dark-coloured object's pixels before learning."
    )
    learned_val_low_percentile: float = Field(
        3.0, description="Percentile of the seen values taken as the object's darkest."
    )
    learned_val_high_percentile: float = Field(
        97.0, description="Percentile of the seen values taken as the object's brightest."
    )
    learned_hue_spread_percentile: float = Field(
        90.0, description="Percentile of the hue distances to the median hue taken as its spread."
    )
    learned_hue_tol_margin_hsv: float = Field(
        4.0, description="Added to the learned hue spread to give the hue tolerance."
    )
    learned_hue_tol_min_hsv: float = Field(6.0, description="Least learned hue tolerance.")
    learned_hue_tol_max_hsv: float = Field(
        12.0,
        description="Greatest learned hue tolerance (wider takes in neighbouring colours: the "
        "orange cube and the red cylinder are 12 hue units apart).",
    )
    learned_sat_min_hsv: float = Field(
        55.0, description="Floor of a learned saturation threshold (chromatic objects)."
    )
    learned_sat_min_dark_hsv: float = Field(
        60.0, description="The same for dark colours (brown, black)."
    )
    learned_sat_min_ratio: float = Field(
        0.55, description="Learned saturation threshold as a fraction of the median saturation."
    )
    learned_val_min_hsv: float = Field(20.0, description="Floor of a learned value threshold.")
    learned_val_min_ratio: float = Field(
        0.55, description="Learned value threshold as a fraction of the darkest seen value."
    )
    learned_val_max_dark_gain: float = Field(
        1.25, description="A dark object's brightest accepted value: this × its brightest seen …"
    )
    learned_val_max_dark_margin_hsv: float = Field(10.0, description="… plus this.")
    camera_elevation_deg: float = Field(
        55.0,
        description="Camera elevation above the table assumed for an object's silhouette "
        "aspect where the catalog has no measured one (the synthetic camera's pitch).",
    )


class DetectConfig(_Group):
    """Matching the named objects to blobs of the first hand-free frame (perception/detect)."""

    max_cost: float = Field(
        4.0, description="Shape + colour cost above which an object is left unassigned rather "
        "than matched to a poor blob."
    )  # fmt: skip
    white_max_cost_ratio: float = Field(
        1.5, description="The limit for white objects, as a multiple of max_cost (no hue to "
        "match: shape and size alone carry their cost)."
    )  # fmt: skip
    tophat_max_cost: float = Field(
        2.5, description="A white object found only by the top-hat must fit its size and shape "
        "this well (the checked cloth's own white patches fit a bowl's size at some place, but "
        "poorly; commit 6ab88e3)."
    )  # fmt: skip
    width_cost_weight: float = Field(
        1.6, description="Cost per unit of |log(blob width / the object's known width)|."
    )
    aspect_cost_weight: float = Field(
        1.5, description="Cost per unit of |log(blob aspect / the object's silhouette aspect)|."
    )
    aspect_min: float = Field(0.05, description="Smallest blob aspect (width / height) compared.")
    solidity_cost_weight: float = Field(
        6.0, description="Cost per unit of solidity (area / convex hull) difference."
    )
    fill_cost_weight: float = Field(
        3.0, description="Cost per unit of fill (area / bounding box) difference."
    )
    hue_cost_scale_hsv: float = Field(
        6.0, description="Median hue distance (hue units) that costs 1."
    )
    dark_val_max_hsv: float = Field(
        150.0, description="A dark (brown, black) object's blob brighter than this costs more."
    )
    bright_val_min_hsv: float = Field(
        110.0, description="Any other object's blob darker than this costs more."
    )
    val_cost_scale_hsv: float = Field(
        30.0, description="Value units beyond those limits that cost 1."
    )
    scale_vote_tol_log: float = Field(
        0.2, description="Implied camera-height scales within this (natural log) of each other "
        "agree (the mode of the votes is the scene's scale)."
    )  # fmt: skip
    scale_vote_colour_cost_max: float = Field(
        1.5, description="A blob votes for the scale of an object whose colour it fits this well."
    )
    scale_min_votes: int = Field(
        2, description="Fewer agreeing blobs than this leave a note (and keep the first scale)."
    )
    white_sat_max_hsv: float = Field(
        60.0, description="Most saturation of a white (or grey) object's pixels."
    )
    whiteness_sat_weight: float = Field(
        2.0, ge=0, description="Whiteness of a pixel is its value minus this many times its "
        "saturation (bright and unsaturated is white); origin not recorded (first backend "
        "commit ab50ba9)."
    )  # fmt: skip
    white_margin_min: float = Field(
        12.0, description="Least whiteness above the table's median for a white object's pixel."
    )
    white_margin_mad: float = Field(
        4.0, description="… or this many median absolute deviations of the table's whiteness."
    )
    tophat_window_frac: int = Field(
        5, description="Top-hat window: the frame width divided by this (wider than any object)."
    )
    tophat_window_min_px: int = Field(15, description="Smallest top-hat window.")
    tophat_margin_min: float = Field(
        20.0, description="Least top-hat response (whiteness) of a white object's pixel."
    )
    tophat_margin_mad: float = Field(
        6.0, description="… or this many median absolute deviations of the table's response."
    )
    shading_margin_min: float = Field(
        20.0, description="Least black-hat response (whiteness) of a white object's shaded "
        "pixel where the frame is over-exposed: a bowl's walls against a table clipped as white "
        "as its rim.  The top-hat's floor (tophat_margin_min), for a table with little texture; "
        "on the seed-4141 videos it was set from, the MAD term (36) decides."
    )  # fmt: skip
    shading_margin_mad: float = Field(
        4.0, description="… or this many median absolute deviations of the table's response, "
        "whichever is larger (seed 4141, complex, exposure ×1.21 and ×1.29: the table's median "
        "response is 8; at 6 MADs a bowl's outline broke in two parts, neither its footprint; "
        "at 4 and 3 it is one ring, at 2 its shadow joins it)."
    )  # fmt: skip
    tophat_rim_px: int = Field(
        4, description="A top-hat patch touching this band along the table's edge is the cloth."
    )
    min_area_px: int = Field(12, description="Smallest blob considered (analysed pixels).")
    min_area_divisor: int = Field(
        6000, description="… or the frame's area divided by this, whichever is larger."
    )
    white_min_area_mult: int = Field(
        4, description="White blobs must be this many times the smallest blob."
    )
    extra_candidates: int = Field(
        6, description="Blobs kept per colour beyond the number of objects of that colour."
    )
    open_px: int = Field(1, description="Radius of the opening that cleans colour masks.")
    white_dilate_px: int = Field(2, description="Dilation joining a white object's bright parts.")


class RimConfig(_Group):
    """Finding a round white container by its outline (perception/rim), where the whiteness
    threshold gives a fragment, a region too big or nothing.  The search's own settings (blur,
    spread, stride, radii, points, quantile, blocked share) were set by hand on seed 6363's
    complex first frames (2b770d6), looking at where the outline landed; the regression test
    ``tests/perception/test_rim.py`` and fixture ``bowl_fragment_complex.mp4`` hold them."""

    edge_blur_px: float = Field(
        1.0, description="Gaussian sigma smoothing the value channel before its gradient."
    )
    edge_spread_px: int = Field(
        1, description="The edge strength is spread over this many pixels each way: a projected "
        "rim misses the rendered one by about a pixel where the plane's scale is a few % off."
    )  # fmt: skip
    edge_directions: int = Field(
        8, description="Directions over a half turn the edge strength is measured across; an "
        "outline point takes the one nearest its normal (22.5° apart: a rim's normal is then "
        "within 11° of one, which keeps 98 % of its edge)."
    )  # fmt: skip
    edge_unit_min: float = Field(
        1.0, description="Floor of the table's median edge strength used as the unit (a "
        "texture-free, noise-free table)."
    )  # fmt: skip
    coarse_stride_px: int = Field(
        4, description="Spacing of the places tried by the coarse search, in pixels."
    )
    coarse_radius_factors: tuple[float, ...] = Field(
        (0.8, 0.9, 1.0, 1.1), description="Radii the coarse search tries (× the catalog's)."
    )
    refine_places: int = Field(
        12, description="The coarse search's best places refined pixel by pixel."
    )
    points: int = Field(64, description="Points sampled along each projected outline.")
    radius_factors: tuple[float, ...] = Field(
        (0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.17),
        description="Radii the refinement tries, as multiples of the catalog's: the plane's "
        "scale comes from a few blobs' widths and is a few % off.",
    )
    score_quantile: float = Field(
        0.25, description="A rim's score is this quantile of the edge strength along it: a rim "
        "is an edge nearly all round, a cloth seam or an object's outline crosses an ellipse at "
        "a few points only."
    )  # fmt: skip
    blocked_frac_max: float = Field(
        0.1, description="Largest fraction of a rim's points off the table or on another "
        "object (or the hand) for the rim to be considered."
    )  # fmt: skip
    min_score: float = Field(
        2.0,
        description="Least score (edge strength in units of the table's median) of an "
        "outline: rules out a featureless table (a plain noisy cloth scores 1.5), not a "
        "patterned one (a checked cloth scores 12; bowls on seed 6363's complex frames 4.6–74, "
        "on its clean ones 79–117).",
    )
    keep_area_ratio: tuple[float, float] = Field(
        (0.6, 1.4), description="The whiteness region is kept where its area is within this "
        "range of the rim's lit inside (perception.rim.lit_inside) and its centre near it "
        "(keep_offset_frac); otherwise the rim's region replaces it.  In the 28 clean videos of "
        "seed 6363 with the bowl, the whiteness region is 0.74–1.11 of it; in the complex ones, "
        "the fragments the whiteness finds are 0.1–0.6 of the clean region and the regions "
        "grown into the bowl's shadow 1.8–3.5."
    )  # fmt: skip
    keep_offset_frac: float = Field(
        0.55, description="… and where its centre is within this fraction of the lit inside's "
        "radius (that of a disc of its area) from the lit inside's centre: 0.23–0.46 in those "
        "28 clean videos (the lit part of the inside lies towards the light)."
    )  # fmt: skip


class TableConfig(_Group):
    """The table region and plane (perception/table)."""

    vertical_fov_deg: float = Field(
        42.0, description="Assumed vertical field of view: the synthetic camera's, and a "
        "phone's in landscape."
    )  # fmt: skip
    default_pitch_deg: float = Field(
        55.0, description="Camera pitch below the horizon when no vanishing point is found."
    )
    pitch_min_deg: float = Field(
        20.0, description="A vanishing point giving a flatter pitch is rejected."
    )
    pitch_max_deg: float = Field(85.0, description="… or a steeper one.")
    patch_rows_frac: tuple[float, float] = Field(
        (0.55, 0.95), description="Rows (fractions of the height) of the patch whose median "
        "colour is the table's."
    )  # fmt: skip
    patch_cols_frac: tuple[float, float] = Field(
        (0.2, 0.8), description="Columns (fractions of the width) of that patch."
    )
    seed_row_frac: float = Field(
        0.85, description="Row (fraction of the height) of the bottom-centre pixel that names "
        "the table's region."
    )  # fmt: skip
    lightness_tol_min: float = Field(
        22.0, description="Least Lab lightness tolerance of table pixels."
    )
    chroma_tol_min: float = Field(10.0, description="Least Lab chroma tolerance of table pixels.")
    tol_mad: float = Field(
        4.0, description="… or this many median absolute deviations of the patch."
    )
    close_kernel_divisor: int = Field(
        80, description="Closing kernel that joins the table region: the width divided by this."
    )
    close_kernel_min_px: int = Field(3, description="Smallest closing kernel.")
    edge_margin_px: int = Field(
        3, description="Outline points this near the frame's border are not an edge."
    )
    edge_slope_half_window_rows: int = Field(
        3, description="Half the rows over which an outline's slope is measured."
    )
    edge_slope_max: float = Field(
        1.5, description="Steepest outline stretch (pixels across per row) kept as a side edge."
    )
    line_min_points: int = Field(8, description="Fewest outline points a side edge is fitted to.")
    line_min_span_px: float = Field(10.0, description="Least height an edge's points must span.")
    line_iterations: int = Field(4, description="Rounds of the robust line fit.")
    line_min_kept: int = Field(6, description="Fewest inliers a round may keep.")
    line_residual_min_px: float = Field(1.5, description="Least inlier residual.")
    line_residual_median: float = Field(
        2.5, description="… or this many times the median residual."
    )
    line_min_kept_frac: float = Field(
        0.5, description="An edge keeps at least this fraction of its points as inliers."
    )


class EventsConfig(_Group):
    """Manipulation events from the tracks and the hand (perception/events)."""

    dwell_min_gap_s: float = Field(0.25, description="Hand dwells closer than this are one.")
    put_down_stop_s: float = Field(
        0.8, description="A stop this long while the hand carries an object, away from its "
        "pick-up and its rest, is a put-down and a pick-up at the same place (synthetic "
        "benchmark: a pick-up or put-down stops the hand 0.73 s (median), a put-down with the "
        "pick-up again 1.8 s; commit 6d19898)."
    )  # fmt: skip
    container_pad_frac: float = Field(
        0.15, description="A container's footprint widened by this fraction of its width."
    )
    behind_box_tip_frac: float = Field(
        0.1, description="An object let go of no lower than this fraction of the box's "
        "silhouette below its top edge, never seen again, was put behind the box (its far wall "
        "hides it; regression: behind_the_box_clean.mp4)."
    )  # fmt: skip
    reach_area_gain: float = Field(
        1.2, description="The hand is at an object within this × √(its area) …"
    )
    reach_margin_px: float = Field(6.0, description="… plus this.")
    container_stop_gap_s: float = Field(
        0.6, description="A hand stop over a container counts this far from the pick-up and the "
        "put-down (commit b224dc1)."
    )  # fmt: skip
    flicker_untouched_s: float = Field(
        1.0, description="A place seen empty when the hand had not been at the object for this "
        "long …"
    )  # fmt: skip
    flicker_back_s: float = Field(
        0.5, description="… the object back at (almost) the same place within this, is a "
        "flicker of its silhouette (a shadow), not a move (commit e68221f)."
    )  # fmt: skip
    flicker_near_gain: float = Field(
        0.6, description="'Almost the same place': within this × √(its area)."
    )


class RelationsConfig(_Group):
    """Placements judged on the table plane (perception/relations)."""

    top_max_distance_m: float = Field(
        0.075, description="Two objects closer than this stand on each other (a relational "
        "place is 0.10 m off; a stacked object's bottom lies a few cm behind its base)."
    )  # fmt: skip
    top_near_m: float = Field(
        0.068, description="Where the silhouette test for top fails, distance decides: beside "
        "a block measured 0.086–0.14 m, on one 0.00–0.055 m (commit d181338)."
    )  # fmt: skip
    top_front_max_m: float = Field(
        0.04, description="One more than this in front of a block stands in front of it, "
        "however near (stacks measure at most 0.024 m in front over the dev seeds; commit "
        "7b334e4)."
    )  # fmt: skip
    top_gap_max: float = Field(
        0.33, description="A silhouette bottom more than this × its height above a block's top "
        "edge stands behind it (stacks: at most 0.24; behind: 0.42–0.55; commit e68221f)."
    )  # fmt: skip
    top_overlap_min: float = Field(
        0.5, description="On top: the columns overlap by at least this × the narrower width."
    )
    top_inside_min: float = Field(
        0.1, description="On top: the bottom edge lies at least this far (fraction of the "
        "block's height) inside the block's silhouette …"
    )  # fmt: skip
    top_inside_max: float = Field(0.95, description="… and at most this far.")
    top_inside_bonus_cap: float = Field(
        0.6, description="The inside fraction adds half itself to the margin, up to this."
    )
    into_radius_round_m: float = Field(
        0.065, description="Seen this near a bowl's centre is inside (the bowl's floor is 0.11 m "
        "across; a relational place is 0.10 m off)."
    )  # fmt: skip
    into_radius_square_m: float = Field(
        0.085, description="The same for the box (its inside is 0.126 m square)."
    )
    into_drawer_depth_min: float = Field(
        0.1, description="Inside the open drawer: at least this far (fraction of the half "
        "width) in from the tray's edge."
    )  # fmt: skip
    box_wall_top_frac: float = Field(
        0.22, description="A silhouette ending above this fraction of the box's height below "
        "its top is behind the box, seen over its wall."
    )  # fmt: skip
    box_front_frac: float = Field(
        0.08, description="A silhouette reaching this fraction of the box's height below the "
        "box's stands in front of it (commit bf8d4ee)."
    )  # fmt: skip
    bowl_centre_height_frac: float = Field(
        0.4, description="A bowl's centre is seen at this fraction of its height (its lit inside)."
    )
    seen_centre_lift_m: float = Field(
        0.005,
        description="An object half hidden by a wall is located at half its height plus this.",
    )
    plane_scale_min: float = Field(
        0.6, description="The container-local stretch of the plane is clamped to at least this …"
    )
    plane_scale_max: float = Field(
        1.6, description="… and at most this (a perturbed camera makes the plane 0.7–1.5× off)."
    )
    tie_ratio: float = Field(
        1.15, description="Two references this close in distance (ratio) are a tie …"
    )
    tie_axis_gain: float = Field(
        0.3, description="… broken by the axis margin when the farther one is this much better "
        "aligned (commit 144b441; test_a_near_tie_goes_to_the_reference_the_offset_runs_along)."
    )  # fmt: skip
    ratio_margin_span: float = Field(
        0.4, description="A horizontal judgement is certain (margin 1) when the next reference "
        "is this much farther (ratio − 1) …"
    )  # fmt: skip
    axis_margin_span: float = Field(
        0.5, description="… and its offset this well aligned with an axis."
    )
    lone_reference_ratio: float = Field(
        9.0, description="The distance ratio given to a judgement with a single reference."
    )


class AnalysisConfig(_Group):
    """The one pass over a video (perception/analysis)."""

    fps: float = Field(
        15.0, description="Analysed frames per second of video (commit 0384c57; the speed "
        "figures in docs/results.md)."
    )  # fmt: skip
    max_side_px: int = Field(
        480, description="Long side of an analysed frame (tracking needs silhouettes, not detail)."
    )
    thumbnail_max_side_px: int = Field(
        320, description="Long side of the analysed frames' thumbnails kept for the run's "
        "pictures (the keyframe strip's tiles are 320 pixels wide)."
    )  # fmt: skip
    thumbnail_budget_mb: float = Field(
        192.0, description="Memory budget (MiB) of those thumbnails."
    )
    uncover_window_s: float = Field(
        1.5, description="How soon after a base seemed to move the one on top must have been "
        "taken off for the move to be the base uncovered (commit af444dc)."
    )  # fmt: skip


class VerifyConfig(_Group):
    """The vision backend's roles (perception/backend)."""

    min_margin: float = Field(
        0.15, description="SpatialVerify: a relation seen with a smaller margin is reported "
        "uncertain (commit 0384c57)."
    )  # fmt: skip


class SceneConfig(_Group):
    """Thresholds of object detection, the table plane, events and placements (perception/detect, objects, table, events, relations, analysis, backend)."""

    appearance: AppearanceConfig = Field(default_factory=AppearanceConfig)
    detect: DetectConfig = Field(default_factory=DetectConfig)
    rim: RimConfig = Field(default_factory=RimConfig)
    table: TableConfig = Field(default_factory=TableConfig)
    events: EventsConfig = Field(default_factory=EventsConfig)
    relations: RelationsConfig = Field(default_factory=RelationsConfig)
    analysis: AnalysisConfig = Field(default_factory=AnalysisConfig)
    verify: VerifyConfig = Field(default_factory=VerifyConfig)


#: The defaults (frozen): what a function given no configuration uses.
SCENE_DEFAULTS = SceneConfig()

__all__ = [
    "SCENE_DEFAULTS",
    "AnalysisConfig",
    "AppearanceConfig",
    "DetectConfig",
    "EventsConfig",
    "RelationsConfig",
    "SceneConfig",
    "TableConfig",
    "VerifyConfig",
]
