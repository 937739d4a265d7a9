"""Tracking the named objects through a video, with the hand as the occluder.

Objects are remembered by *where they rest*.  Each resting object has a footprint (its silhouette
where it was last confirmed), and every analysed frame asks of it: is the footprint visible (not
under the hand region), and does it still show the object's colour?  A visible footprint that lost
its colour means the object left (it was picked); a footprint under the hand says nothing — the
object is *held or hidden*, not gone.  New blobs of a colour that no resting footprint explains
are candidates; one that stays still, away from the hand, for a moment is an arrival and goes to
the object of that colour that left most recently.  Identity therefore comes from history, not
from appearance, once the first frame has told same-coloured objects apart by shape.

Fixtures (bowl, box, drawer) never move; the drawer's tray does, and is measured as the lowest
row of the drawer's colour under its carcass: a step down is an ``open``, a step up a ``close``.
What lay in the tray rides along — it vanishes when the drawer shuts and comes back when it
opens, which is not a pick.

The package, one job per module: :mod:`.records` (the result records), :mod:`.state` (what the
tracker remembers between frames), :mod:`.start` (the first frame), :mod:`.presence` (is a
resting object still there), :mod:`.departures` (it left, or moved nearby), :mod:`.arrivals`
(candidates, arrivals and which object claims them), :mod:`.drawer` (the tray's state machine),
:mod:`.colour_groups` (colour groups and the per-pixel label map), :mod:`.footprints` (shared
silhouette geometry) and :mod:`.tracker` (the frame loop).  Every threshold is a field of
:class:`~longvil.perception.config.tracking.TrackingConfig`.
"""

from __future__ import annotations

from longvil.perception.tracking.colour_groups import colour_groups, label_map
from longvil.perception.tracking.drawer import timed_by_hand
from longvil.perception.tracking.records import (
    Candidate,
    Departure,
    DrawerEvent,
    DrawerReading,
    Group,
    ObjectTrack,
    Rest,
    State,
    Tracking,
)
from longvil.perception.tracking.tracker import Tracker, track

__all__ = [
    "Candidate",
    "Departure",
    "DrawerEvent",
    "DrawerReading",
    "Group",
    "ObjectTrack",
    "Rest",
    "State",
    "Tracker",
    "Tracking",
    "colour_groups",
    "label_map",
    "timed_by_hand",
    "track",
]
