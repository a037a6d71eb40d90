"""The terrains of Fig. 4: a catalogue of named height profiles along x, built from boxes.

Every terrain is a piecewise-linear height profile z(x), constant across its width of
``WIDTH_M`` in y, on top of an infinite plane at z = 0. Flat pieces and stair treads become boxes
standing on the plane; slopes become boxes tilted so that their top face runs along the profile.
The robot starts at x = 0, facing +x, with 2 m of flat ground behind it, on the first piece of
the profile.

Combined terrains (Fig. 4b): the robot starts in the middle of a flat l0 = 1 m; then a unit
``ascent | descent | flat l2`` is repeated N = 10 times, l2 = 1.65 m. An ascent or a descent
spans l1 = 1 m horizontally: a slope rises 2·h = 0.30 m over it, a flight of stairs is two
risers of h = 0.15 m on treads of l1 / 2. The paper gives l0, l1, l2, h and N but not how they
combine; this reading fits §4.6's timeline of the upslope-downstairs walk (descent from 2.4 s)
and is recorded, with the evidence, in ``docs/interpretations.md``. Fig. 4 does not say whether
h is one riser or the rise of a flight: ``H_READINGS`` names both, ``riser`` (the default, above)
and ``flight`` (an ascent rises h over l1: two risers of h / 2 = 0.075 m, a slope of h).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import numpy.typing as npt

LEAD_IN_M = 2.0
"""Flat ground behind the start position, so the robot never steps off the profile backwards."""
WIDTH_M = 40.0
"""Extent of every terrain across y, centred on the robot's line: wide enough that a policy which
turns and walks along a riser's face meets no side edge within an episode (interpretation 63)."""
FRICTION = 1.0
"""Lateral friction coefficient of every terrain surface."""

L0_M, L1_M, L2_M, STEP_RISE_M, UNITS = 1.0, 1.0, 1.65, 0.15, 10
"""Fig. 4's combined-terrain parameters: l0, l1, l2, h and N."""
H_READINGS = {"riser": STEP_RISE_M, "flight": STEP_RISE_M / 2}
"""How Fig. 4's h is read → the height of one riser: h itself, or half of a flight's rise h."""
DEFAULT_H_READING = "riser"
"""The study's reading of h (interpretation 59); ``flight`` is the alternative it also trains."""
STAIR_TREAD_M = L1_M / 2
"""Tread of every stair in the catalogue (two steps over l1)."""
STAIRS_COUNT = 10
"""Number of steps of the basic stairs terrains."""
SLOPE_LENGTH_M = 30.0
"""Horizontal length of the basic slope terrains (more than any episode walks)."""
LANDING_M = 30.0
"""Flat top of the basic rising stairs (more than any episode walks): a robot that climbs all
``STAIRS_COUNT`` steps walks on, instead of dropping off their top to the plane."""


@dataclass(frozen=True)
class Piece:
    """One linear piece of a profile: height goes from ``z_start_m`` to ``z_end_m`` over x."""

    x_start_m: float
    x_end_m: float
    z_start_m: float
    z_end_m: float


@dataclass(frozen=True)
class Feature:
    """An ascent or descent of a profile: a stair's riser (``x_start_m == x_end_m``) or a slope."""

    kind: str
    """``step_up``, ``step_down``, ``slope_up`` or ``slope_down``."""
    x_start_m: float
    x_end_m: float


@dataclass(frozen=True)
class Terrain:
    """A named height profile; ``pieces`` are contiguous in x and sorted."""

    name: str
    pieces: tuple[Piece, ...]

    def height_m(self, x: npt.ArrayLike, y: npt.ArrayLike = 0.0) -> np.ndarray:
        """Height of the terrain surface under (x, y); the plane (0 m) outside the profile, in x
        or beyond the terrain's side edges at |y| = ``WIDTH_M`` / 2."""
        x = np.asarray(x, dtype=float)
        on_width = np.abs(np.asarray(y, dtype=float)) <= WIDTH_M / 2
        z = np.zeros(np.broadcast(x, on_width).shape)
        for p in self.pieces:
            inside = (x >= p.x_start_m) & (x < p.x_end_m) & on_width
            frac = (x - p.x_start_m) / (p.x_end_m - p.x_start_m)
            z = np.where(inside, p.z_start_m + frac * (p.z_end_m - p.z_start_m), z)
        return z

    def features(self) -> tuple[Feature, ...]:
        """The ascents and descents along x, in order: every riser of a stair (``step_up`` /
        ``step_down``, zero length) and every slope (``slope_up`` / ``slope_down``)."""
        found: list[Feature] = []
        for before, piece in zip(self.pieces, self.pieces[1:], strict=False):
            if piece.z_start_m != before.z_end_m:
                kind = "step_up" if piece.z_start_m > before.z_end_m else "step_down"
                found.append(Feature(kind, piece.x_start_m, piece.x_start_m))
        for piece in self.pieces:
            if piece.z_end_m != piece.z_start_m:
                kind = "slope_up" if piece.z_end_m > piece.z_start_m else "slope_down"
                found.append(Feature(kind, piece.x_start_m, piece.x_end_m))
        found.sort(key=lambda f: f.x_start_m)
        return tuple(found)

    def digest(self) -> str:
        """SHA-256 of the terrain's geometry (its pieces and width): a walking record made on
        another geometry of the same name is stale."""
        pieces = [(p.x_start_m, p.x_end_m, p.z_start_m, p.z_end_m) for p in self.pieces]
        return hashlib.sha256(json.dumps([self.name, WIDTH_M, pieces]).encode()).hexdigest()

    def build(self, client) -> list[int]:
        """Create the terrain's static bodies in a PyBullet client; returns their ids."""
        bodies = [_plane(client)]
        for p in self.pieces:
            if p.z_start_m == p.z_end_m == 0.0:
                continue
            bodies.append(_piece_body(client, p))
        return bodies


def _plane(client) -> int:
    shape = client.createCollisionShape(client.GEOM_PLANE)
    body = client.createMultiBody(0, shape)
    client.changeDynamics(body, -1, lateralFriction=FRICTION)
    return body


def _piece_body(client, p: Piece) -> int:
    """A solid under the piece, from the plane up to its top face: a box for a flat piece, a
    prism with vertical ends for a slope (so that a slope ending at a step down has a clean
    edge)."""
    length = p.x_end_m - p.x_start_m
    if p.z_start_m == p.z_end_m:
        half = [length / 2, WIDTH_M / 2, p.z_start_m / 2]
        shape = client.createCollisionShape(client.GEOM_BOX, halfExtents=half)
        visual = client.createVisualShape(client.GEOM_BOX, halfExtents=half, rgbaColor=COLOUR)
        centre = [p.x_start_m + length / 2, 0.0, p.z_start_m / 2]
    else:
        outline = [(p.x_start_m, 0.0), (p.x_end_m, 0.0), (p.x_end_m, p.z_end_m)]
        outline += [(p.x_start_m, p.z_start_m)]
        outline = [c for i, c in enumerate(outline) if c not in outline[:i]]  # z = 0 corners
        vertices, indices = _prism(outline)
        shape = client.createCollisionShape(client.GEOM_MESH, vertices=vertices)
        visual = client.createVisualShape(
            client.GEOM_MESH, vertices=vertices, indices=indices, rgbaColor=COLOUR
        )
        centre = [0.0, 0.0, 0.0]
    body = client.createMultiBody(0, shape, visual, centre)
    client.changeDynamics(body, -1, lateralFriction=FRICTION)
    return body


COLOUR = [0.6, 0.6, 0.55, 1.0]


def _prism(outline: list[tuple[float, float]]) -> tuple[list[list[float]], list[int]]:
    """The convex (x, z) polygon ``outline`` extruded across the terrain's width: its vertices
    (the first copy at −y, the second at +y) and its faces as triangles of vertex indices."""
    n = len(outline)
    vertices = [[x, y, z] for y in (-WIDTH_M / 2, WIDTH_M / 2) for x, z in outline]
    caps = [(0, i, i + 1) for i in range(1, n - 1)] + [
        (n, n + i + 1, n + i) for i in range(1, n - 1)
    ]
    sides = []
    for i in range(n):
        j = (i + 1) % n
        sides += [(i, j + n, j), (i, i + n, j + n)]
    return vertices, [k for triangle in caps + sides for k in triangle]


class _ProfileBuilder:
    """Appends pieces left to right, starting from the lead-in behind the robot."""

    def __init__(self, start_height_m: float = 0.0):
        self.x = -LEAD_IN_M
        self.z = start_height_m
        self.pieces: list[Piece] = []

    def flat(self, length_m: float) -> _ProfileBuilder:
        self.pieces.append(Piece(self.x, self.x + length_m, self.z, self.z))
        self.x += length_m
        return self

    def slope(self, length_m: float, rise_m: float) -> _ProfileBuilder:
        self.pieces.append(Piece(self.x, self.x + length_m, self.z, self.z + rise_m))
        self.x += length_m
        self.z += rise_m
        return self

    def stairs(self, steps: int, rise_m: float) -> _ProfileBuilder:
        """``steps`` treads of ``STAIR_TREAD_M``, each ``rise_m`` above the last (< 0: down)."""
        for _ in range(steps):
            self.z += rise_m
            self.flat(STAIR_TREAD_M)
        return self


def _ascents(riser_m: float) -> dict[str, Callable[[_ProfileBuilder], _ProfileBuilder]]:
    """The ascents and descents of a combined terrain's unit, each over l1 and rising two
    risers: a slope or a flight of two stairs."""
    return {
        "up": lambda b: b.slope(L1_M, 2 * riser_m),
        "down": lambda b: b.slope(L1_M, -2 * riser_m),
        "upstairs": lambda b: b.stairs(2, riser_m),
        "downstairs": lambda b: b.stairs(2, -riser_m),
    }


COMBINED = {
    "up_downslope": ("up", "down"),
    "up_downstairs": ("upstairs", "downstairs"),
    "upslope_downstairs": ("up", "downstairs"),
    "upstairs_downslope": ("upstairs", "down"),
}
"""The combined terrains of Fig. 4(b): (ascent, descent) of their unit."""


def _combined(name: str, riser_m: float) -> Terrain:
    ascent, descent = (_ascents(riser_m)[part] for part in COMBINED[name])
    b = _ProfileBuilder().flat(LEAD_IN_M + L0_M / 2)
    for _ in range(UNITS):
        ascent(b)
        descent(b)
        b.flat(L2_M)
    return Terrain(name, tuple(b.pieces))


def _slope(angle_deg: float) -> Terrain:
    if not 0.0 < angle_deg < 45.0:
        raise ValueError(f"slope angle must lie in (0, 45) degrees, got {angle_deg}")
    rise = SLOPE_LENGTH_M * math.tan(math.radians(angle_deg))
    pieces = _ProfileBuilder().flat(LEAD_IN_M + 1.0).slope(SLOPE_LENGTH_M, rise).pieces
    return Terrain(f"slope_{angle_deg:g}", tuple(pieces))


def _stairs(direction: str, riser_m: float) -> Terrain:
    total = STAIRS_COUNT * riser_m
    if direction == "up":
        b = _ProfileBuilder().flat(LEAD_IN_M + 1.0).stairs(STAIRS_COUNT, riser_m).flat(LANDING_M)
    else:
        b = _ProfileBuilder(total).flat(LEAD_IN_M + 1.0).stairs(STAIRS_COUNT, -riser_m)
    return Terrain(f"stairs_{direction}", tuple(b.pieces))


CATALOGUE: tuple[str, ...] = (
    "flat",
    "slope_15",
    "slope_20",
    "stairs_up",
    "stairs_down",
    *COMBINED,
)
"""The named terrains of Fig. 4; ``slope_<degrees>`` accepts any angle in (0, 45)."""

_SLOPE_NAME = re.compile(r"slope_(\d+(?:\.\d+)?)")


RISER_RANGE_M = (0.02, 0.25)
"""Risers a terrain may be built with instead of its h reading's (``get_terrain``'s ``riser_m``)."""


def get_terrain(
    name: str, h_reading: str = DEFAULT_H_READING, riser_m: float | None = None
) -> Terrain:
    """The terrain called ``name``, its stairs and combined slopes built under ``h_reading``
    (``H_READINGS``), or with risers of ``riser_m`` when given (within ``RISER_RANGE_M``); an
    unknown name or reading is an error that lists the choices."""
    if h_reading not in H_READINGS:
        raise ValueError(f"unknown h_reading {h_reading!r}; choose one of {list(H_READINGS)}")
    riser = H_READINGS[h_reading]
    if riser_m is not None:
        low, high = RISER_RANGE_M
        if not low <= riser_m <= high:
            raise ValueError(f"riser_m must be in [{low}, {high}] m, got {riser_m!r}")
        riser = float(riser_m)
    if name == "flat":
        return Terrain("flat", ())
    if name in COMBINED:
        return _combined(name, riser)
    if name in ("stairs_up", "stairs_down"):
        return _stairs(name.removeprefix("stairs_"), riser)
    match = _SLOPE_NAME.fullmatch(name)
    if match:
        return _slope(float(match.group(1)))
    raise ValueError(
        f"unknown terrain {name!r}; choose one of {list(CATALOGUE)} "
        "(or slope_<degrees> for any angle in (0, 45))"
    )


@cache
def shaped_by_h(name: str) -> bool:
    """Whether Fig. 4's h enters the shape of the terrain called ``name`` (its stairs and
    combined slopes): whether the readings of ``H_READINGS`` build it differently. Flat ground
    and the plain slopes are the same terrain under every reading."""
    first, *others = (get_terrain(name, reading) for reading in H_READINGS)
    return any(other != first for other in others)
