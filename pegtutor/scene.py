"""The one world of the course: a table with a hole, walls, obstacles and a block.

Every other part of pegtutor takes its geometry from a :class:`Scene`:

- the grid world (notebooks 01-04) is the scene cut into N x N cells (:meth:`Scene.occupancy`);
- the pymunk arm sandbox (notebook 05) builds its static bodies from :meth:`Scene.solids`;
- the demo videos (notebook 03) are camera renderings of the scene;
- the constrained cost of PILCO (notebook 09) places its penalties on the scene's obstacles.

Coordinates are world coordinates in metres: ``x`` to the right, ``y`` up, the workspace is
``[0, width] x [0, height]``.  The table fills the workspace below ``table_height``, except for
the hole, a rectangular slot of ``hole_width`` by ``hole_depth`` centred on ``hole_x``.  The
block is a square of side ``block_size``; "the block's position" always means its centre.
The block starts at ``start`` and must come to rest at ``target``, on the floor of the hole.

Taught in ``00_welcome.ipynb``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "COLORS",
    "Rect",
    "Scene",
    "default_scene",
    "draw_grid_lines",
    "draw_scene",
    "obstacle_scene",
]

#: Colours (RGB, 0-255) shared by every picture of the scene: matplotlib figures, the
#: sandbox renderer and the demo-video renderer all use these, so the views look alike.
COLORS: dict[str, tuple[int, int, int]] = {
    "background": (236, 240, 244),
    "table": (150, 111, 72),
    "hole": (92, 64, 40),
    "wall": (110, 116, 124),
    "obstacle": (170, 60, 60),
    "block": (40, 110, 220),
    "target": (30, 160, 90),
    "start": (240, 160, 30),
    "arm": (70, 70, 80),
}

KINDS = ("table", "wall", "obstacle")


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle of solid material, ``[x0, x1] x [y0, y1]`` in metres.

    ``kind`` is ``"table"``, ``"wall"`` or ``"obstacle"``; ``name`` says which one it is
    (``"table left"``, ``"left wall"``, ...) in contact reports.
    """

    x0: float
    y0: float
    x1: float
    y1: float
    kind: str = "obstacle"
    name: str = ""

    def __post_init__(self) -> None:
        values = np.array([self.x0, self.y0, self.x1, self.y1], dtype=float)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"Rect {self.name or ''} has non-finite corners {values.tolist()}")
        if not (self.x1 > self.x0 and self.y1 > self.y0):
            raise ValueError(
                f"Rect {self.name!r} needs x0 < x1 and y0 < y1, got "
                f"x0={self.x0}, x1={self.x1}, y0={self.y0}, y1={self.y1}"
            )
        if self.kind not in KINDS:
            raise ValueError(f"Rect kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def center(self) -> np.ndarray:
        """Centre ``(x, y)`` of the rectangle, shape (2,)."""
        return np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2])

    @property
    def size(self) -> np.ndarray:
        """Width and height ``(w, h)``, shape (2,)."""
        return np.array([self.x1 - self.x0, self.y1 - self.y0])

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each point lies inside the rectangle (boundary included).

        ``points`` has shape (..., 2); the result has shape (...,).
        """
        p = np.asarray(points, dtype=float)
        return (
            (p[..., 0] >= self.x0)
            & (p[..., 0] <= self.x1)
            & (p[..., 1] >= self.y0)
            & (p[..., 1] <= self.y1)
        )

    def distance_to_box(self, centres: np.ndarray, half: float) -> np.ndarray:
        """Gap between this rectangle and squares of half-side ``half`` centred at ``centres``.

        Zero where they touch or overlap.  ``centres`` (..., 2) -> (...,).
        """
        p = np.asarray(centres, dtype=float)
        c, s = self.center, self.size / 2
        dx = np.maximum(np.abs(p[..., 0] - c[0]) - (s[0] + half), 0.0)
        dy = np.maximum(np.abs(p[..., 1] - c[1]) - (s[1] + half), 0.0)
        return np.hypot(dx, dy)

    def overlaps_box(self, centres: np.ndarray, half: float) -> np.ndarray:
        """Whether squares of half-side ``half`` at ``centres`` overlap the rectangle's interior."""
        p = np.asarray(centres, dtype=float)
        c, s = self.center, self.size / 2
        eps = 1e-9  # touching (within rounding) is not overlapping
        return (np.abs(p[..., 0] - c[0]) < s[0] + half - eps) & (
            np.abs(p[..., 1] - c[1]) < s[1] + half - eps
        )


def _as_points(points: np.ndarray, what: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape == () or p.shape[-1] != 2:
        raise ValueError(f"{what} must have shape (..., 2) of (x, y) in metres, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} contain NaN or infinite values")
    return p


@dataclass(frozen=True)
class Scene:
    """The world of the course, in metres (see the module docstring for the layout).

    Parameters
    ----------
    width, height
        Size of the workspace ``[0, width] x [0, height]``.  Outside it is solid.
    table_height
        Height of the table surface.
    hole_x, hole_width, hole_depth
        Centre, width and depth of the hole cut into the table.
    block_size
        Side of the square block.
    start
        Start of the block's centre, ``(x, y)``.
    walls, obstacles
        Extra solid rectangles: walls standing on the table, free-floating obstacles.
        The left and right sides of the workspace are always walls.

    Notes
    -----
    Use :func:`default_scene`, :func:`obstacle_scene` or :meth:`replace` to make variants.
    Impossible scenes raise ``ValueError`` saying what is wrong.
    """

    width: float = 1.0
    height: float = 1.0
    table_height: float = 0.4
    hole_x: float = 0.7
    hole_width: float = 0.12
    hole_depth: float = 0.2
    block_size: float = 0.05
    start: tuple[float, float] = (0.2, 0.75)
    walls: tuple[Rect, ...] = field(default_factory=tuple)
    obstacles: tuple[Rect, ...] = field(default_factory=tuple)

    # -- validation -------------------------------------------------------------------
    def __post_init__(self) -> None:
        object.__setattr__(self, "start", tuple(float(v) for v in self.start))
        object.__setattr__(self, "walls", tuple(self.walls))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        numbers = {
            "width": self.width,
            "height": self.height,
            "table_height": self.table_height,
            "hole_x": self.hole_x,
            "hole_width": self.hole_width,
            "hole_depth": self.hole_depth,
            "block_size": self.block_size,
        }
        for name, value in numbers.items():
            if not np.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        for name in ("width", "height", "hole_width", "hole_depth", "block_size"):
            if numbers[name] <= 0:
                raise ValueError(f"{name} must be positive, got {numbers[name]}")
        if len(self.start) != 2 or not np.all(np.isfinite(self.start)):
            raise ValueError(f"start must be a finite (x, y) pair, got {self.start}")
        if not 0 < self.table_height < self.height:
            raise ValueError(
                f"table_height={self.table_height} must lie inside the workspace (0, {self.height})"
            )
        if self.hole_width >= self.width:
            raise ValueError(
                f"the hole ({self.hole_width} m wide) is wider than the table ({self.width} m)"
            )
        left, right = self.hole_x - self.hole_width / 2, self.hole_x + self.hole_width / 2
        if left <= 0 or right >= self.width:
            raise ValueError(
                f"the hole spans x = {left:.3f}..{right:.3f} m, which leaves the table "
                f"(0..{self.width} m): move hole_x or make the hole narrower"
            )
        if self.hole_depth >= self.table_height:
            raise ValueError(
                f"the hole ({self.hole_depth} m deep) is deeper than the table "
                f"({self.table_height} m high)"
            )
        if self.block_size >= self.hole_width:
            raise ValueError(
                f"the block ({self.block_size} m) is larger than the hole ({self.hole_width} m): "
                "it could never go in"
            )
        if self.block_size >= self.hole_depth:
            raise ValueError(
                f"the block ({self.block_size} m) is taller than the hole is deep "
                f"({self.hole_depth} m)"
            )
        for rect in (*self.walls, *self.obstacles):
            if not isinstance(rect, Rect):
                raise ValueError(f"walls and obstacles must be Rect objects, got {rect!r}")
        hits = self.touching(self.start, tol=0.0, overlap_only=True)
        if hits:
            raise ValueError(
                f"the start {self.start} puts the block inside solid material ({', '.join(hits)})"
            )
        hits = self.touching(self.target, tol=0.0, overlap_only=True)
        if hits:
            raise ValueError(f"the target {tuple(self.target)} is blocked by {', '.join(hits)}")

    def replace(self, **changes) -> Scene:
        """A copy of the scene with some fields changed (validated like a new scene)."""
        return dataclasses.replace(self, **changes)

    def with_obstacle(
        self, x: float = 0.45, width: float = 0.05, height: float = 0.22, kind: str = "wall"
    ) -> Scene:
        """A copy with a rectangle of solid standing on the table, centred on ``x``.

        With the defaults it stands between the start and the hole, so that the straight line
        from start to target passes through it.
        """
        rect = Rect(
            x - width / 2,
            self.table_height,
            x + width / 2,
            self.table_height + height,
            kind=kind,
            name=f"{kind} at x={x:.2f}",
        )
        if kind == "wall":
            return self.replace(walls=(*self.walls, rect))
        return self.replace(obstacles=(*self.obstacles, rect))

    # -- derived geometry -------------------------------------------------------------
    @property
    def target(self) -> np.ndarray:
        """Target of the block's centre: resting on the floor of the hole, shape (2,)."""
        return np.array([self.hole_x, self.table_height - self.hole_depth + self.block_size / 2])

    @property
    def start_xy(self) -> np.ndarray:
        """The start as an array, shape (2,)."""
        return np.array(self.start, dtype=float)

    @property
    def hole(self) -> Rect:
        """The hole's cavity as a rectangle (it is empty space, not solid)."""
        return Rect(
            self.hole_x - self.hole_width / 2,
            self.table_height - self.hole_depth,
            self.hole_x + self.hole_width / 2,
            self.table_height,
            kind="table",
            name="hole",
        )

    def solids(self) -> tuple[Rect, ...]:
        """Every piece of solid material, as rectangles.

        The table is three rectangles (left of the hole, right of the hole, below the hole);
        the sides of the workspace are walls 0.05 m thick just outside it; then the scene's
        own walls and obstacles.
        """
        h = self.hole
        t = 0.05
        table = (
            Rect(0.0, 0.0, h.x0, self.table_height, "table", "table left"),
            Rect(h.x1, 0.0, self.width, self.table_height, "table", "table right"),
            Rect(h.x0, 0.0, h.x1, h.y0, "table", "hole floor"),
        )
        sides = (
            Rect(-t, 0.0, 0.0, self.height, "wall", "left wall"),
            Rect(self.width, 0.0, self.width + t, self.height, "wall", "right wall"),
        )
        return (*table, *sides, *self.walls, *self.obstacles)

    # -- questions about points and the block ------------------------------------------
    def inside_workspace(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` lie in ``[0, width] x [0, height]``."""
        p = _as_points(points)
        return (
            (p[..., 0] >= 0)
            & (p[..., 0] <= self.width)
            & (p[..., 1] >= 0)
            & (p[..., 1] <= self.height)
        )

    def is_solid(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` are inside solid material (or outside the workspace).

        Boundaries count as solid.  Returns a boolean array of shape (...,).
        """
        p = _as_points(points)
        solid = ~self.inside_workspace(p)
        for rect in self.solids():
            solid |= rect.contains(p)
        return solid

    def in_hole(self, points: np.ndarray) -> np.ndarray:
        """Whether points ``(..., 2)`` are inside the hole's cavity (below the table surface)."""
        p = _as_points(points)
        h = self.hole
        return (p[..., 0] > h.x0) & (p[..., 0] < h.x1) & (p[..., 1] > h.y0) & (p[..., 1] < h.y1)

    def block_in_hole(self, centres: np.ndarray) -> np.ndarray:
        """Whether the whole block, centred at ``centres (..., 2)``, is below the table surface."""
        p = _as_points(centres, "centres")
        half = self.block_size / 2
        return self.in_hole(p) & (p[..., 1] + half <= self.table_height)

    def block_collides(self, centres: np.ndarray) -> np.ndarray:
        """Whether the block at ``centres (..., 2)`` overlaps solid material or leaves the workspace."""
        p = _as_points(centres, "centres")
        half = self.block_size / 2
        hit = (p[..., 1] + half > self.height) | (p[..., 1] - half < 0)
        for rect in self.solids():
            hit |= rect.overlaps_box(p, half)
        return hit

    def block_clearance(self, centres: np.ndarray) -> np.ndarray:
        """Smallest gap (m) between the block at ``centres (..., 2)`` and any solid; 0 on contact."""
        p = _as_points(centres, "centres")
        half = self.block_size / 2
        gaps = [rect.distance_to_box(p, half) for rect in self.solids()]
        return np.min(np.stack(gaps, axis=0), axis=0)

    def touching(
        self, centre: np.ndarray, tol: float = 1e-3, overlap_only: bool = False
    ) -> list[str]:
        """Names of the solids the block at one ``centre (2,)`` touches (gap <= ``tol``).

        With ``overlap_only`` only solids it actually overlaps are named.
        """
        p = _as_points(centre, "centre")
        if p.shape != (2,):
            raise ValueError(f"touching() takes one centre of shape (2,), got {p.shape}")
        half = self.block_size / 2
        names = []
        for rect in self.solids():
            if overlap_only:
                if rect.overlaps_box(p, half):
                    names.append(rect.name)
            elif rect.distance_to_box(p, half) <= tol:
                names.append(rect.name)
        return names

    # -- the grid view ------------------------------------------------------------------
    def cell_size(self, n: int) -> np.ndarray:
        """Size ``(dx, dy)`` in metres of one cell of the N x N grid."""
        return np.array([self.width / n, self.height / n])

    def to_cell(self, points: np.ndarray, n: int) -> np.ndarray:
        """Grid cell ``(ix, iy)`` of points ``(..., 2)`` on the N x N grid, ints of shape (..., 2).

        ``ix`` counts columns from the left, ``iy`` rows from the bottom (world ``y`` up).
        Points on the far edge belong to the last cell.
        """
        p = _as_points(points)
        # the small offset puts points on a cell boundary (0.7 / 0.1 = 6.999...) in the upper cell
        idx = np.floor(p / self.cell_size(n) + 1e-9).astype(int)
        return np.clip(idx, 0, n - 1)

    def cell_center(self, cells: np.ndarray, n: int) -> np.ndarray:
        """World coordinates of the centres of cells ``(..., 2)`` = ``(ix, iy)``."""
        c = np.asarray(cells)
        return (c + 0.5) * self.cell_size(n)

    def occupancy(self, n: int) -> np.ndarray:
        """Blocked cells of the N x N grid: ``blocked[iy, ix]`` is True where the cell's centre
        lies in solid material.  Row 0 is the bottom row.

        Raises ``ValueError`` if the grid is too coarse to keep the hole open at the start or
        target cell.
        """
        if int(n) != n or n < 2:
            raise ValueError(f"grid size must be an integer >= 2, got {n}")
        n = int(n)
        ix, iy = np.meshgrid(np.arange(n), np.arange(n))
        centres = self.cell_center(np.stack([ix, iy], axis=-1), n)
        blocked = self.is_solid(centres)
        for name, point in (("start", self.start_xy), ("target", self.target)):
            cx, cy = self.to_cell(point, n)
            if blocked[cy, cx]:
                raise ValueError(
                    f"on a {n}x{n} grid the {name} cell ({cx}, {cy}) is blocked: the grid is "
                    "too coarse for this scene"
                )
        return blocked


def default_scene() -> Scene:
    """The course's standard scene: a 1 m x 1 m workspace, a 12 cm hole at x = 0.7 m."""
    return Scene()


def obstacle_scene() -> Scene:
    """The standard scene with a wall on the table between the start and the hole."""
    return Scene().with_obstacle()


# -- drawing ------------------------------------------------------------------------------
def _rgb(name: str) -> tuple[float, float, float]:
    return tuple(c / 255 for c in COLORS[name])


def draw_grid_lines(ax, scene: Scene, n: int, alpha: float = 0.4) -> None:
    """Draw the cell boundaries of the scene's N x N grid on ``ax`` (thin black lines)."""
    for v in np.linspace(0, scene.width, n + 1):
        ax.axvline(v, color="k", lw=0.3, alpha=alpha, zorder=2)
    for v in np.linspace(0, scene.height, n + 1):
        ax.axhline(v, color="k", lw=0.3, alpha=alpha, zorder=2)


def draw_scene(
    scene: Scene,
    ax=None,
    block_at: np.ndarray | None = None,
    show_start_target: bool = True,
    grid: int | None = None,
    title: str | None = None,
):
    """Draw the scene with matplotlib and return the axes.

    Parameters
    ----------
    scene
        The scene to draw.
    ax
        Axes to draw on; a new figure is made if None.
    block_at
        Draw the block at this centre ``(2,)`` (default: at the start).
    show_start_target
        Mark the start and the target of the block's centre.
    grid
        Overlay the lines of an N x N grid, shading blocked cells.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    ax.set_facecolor(_rgb("background"))
    for rect in scene.solids():
        ax.add_patch(
            Rectangle(
                (rect.x0, rect.y0),
                rect.x1 - rect.x0,
                rect.y1 - rect.y0,
                color=_rgb(rect.kind),
                zorder=1,
            )
        )
    if grid is not None:
        blocked = scene.occupancy(grid)
        ax.imshow(
            np.where(blocked, 0.0, np.nan),
            origin="lower",
            extent=(0, scene.width, 0, scene.height),
            cmap="gray",
            alpha=0.35,
            zorder=2,
        )
        draw_grid_lines(ax, scene, grid)
    centre = scene.start_xy if block_at is None else np.asarray(block_at, dtype=float)
    b = scene.block_size
    ax.add_patch(Rectangle(centre - b / 2, b, b, color=_rgb("block"), zorder=3, label="block"))
    if show_start_target:
        ax.plot(*scene.start_xy, "o", color=_rgb("start"), ms=7, zorder=4, label="start")
        ax.plot(*scene.target, "*", color=_rgb("target"), ms=14, zorder=4, label="target")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlim(-0.05, scene.width + 0.05)
    ax.set_ylim(0, scene.height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    return ax
