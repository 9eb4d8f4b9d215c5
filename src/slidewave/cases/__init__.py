"""The thesis' cases (SPEC.md section 3: C1-C8) and the core's own, as builders over the examples.

Each case is a shipped example file plus what the thesis ran: its section, its cell size and a
grid at that resolution that suits the multigrid (cell counts with several factors of 2), and the
reference height that the pile-shape measures divide by.

    from slidewave.cases import build
    case = build("C4")                                  # the example: coarse, laptop-sized
    case = build("C4", resolution="thesis")             # dx = 1.74 x 1.79 mm, as in II.3
    case = build("C2-a05", "thesis", ['materials.sand.viscosity={model="mohr_coulomb", phi=36.5}'])

Cases that are not built yet (C5-C8) are listed with what they need; ``build`` refuses them with
one line that says so. ``slidewave cases`` prints the table and copies the example files.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from slidewave import examples_dir
from slidewave.io.case import Case, CaseError, load_case

__all__ = ["CaseInfo", "CASES", "get", "build", "example_path", "RESOLUTIONS"]

RESOLUTIONS = ("example", "thesis")


@dataclass(frozen=True)
class CaseInfo:
    """One case. ``thesis_cells``: a grid at (about) the thesis' cell size ``thesis_dx_mm``;
    ``h0``: reference height [m] of the shape measures (max dz / h0); ``example``: the file stem
    in ``slidewave/examples`` (None: not built yet, ``note`` says what it needs)."""

    id: str
    title: str
    thesis: str
    example: str | None
    thesis_cells: tuple[int, ...] | None = None
    thesis_dx_mm: float | None = None
    h0: float | None = None
    note: str = ""

    @property
    def built(self) -> bool:
        return self.example is not None


CASES: dict[str, CaseInfo] = {c.id: c for c in (
    CaseInfo("C1", "element test of the yield criteria (DP, MC, MN)", "I.3, Table I.1", None,
             note="a rheology tool, not a flow case: slidewave rheology element-test"),
    CaseInfo("C2-a05", "axisymmetric cylinder collapse, h0/r0 = 1/2 (Lube et al. 2004)", "I.4.1, Figs. I.6-I.8",
             "lube_cylinder_a05", (300, 120), 1.67, 0.1,
             note="the thesis' own dx; 300x120 stops the multigrid at 75x30 (smoothed, not solved exactly: "
                  "slower per step), 320x128 (1.56 mm) coarsens to 20x8"),
    CaseInfo("C2-a2", "axisymmetric cylinder collapse, h0/r0 = 2 (Lube et al. 2004)", "I.4.1, Figs. I.9-I.11",
             "lube_cylinder_a2", (256, 192), 1.67, 0.2,
             note="dx 1.56 mm: 240x180 (1.67 mm) stops the multigrid at 60x45"),
    CaseInfo("C3", "axisymmetric ring collapse, h0/r0 = 1, r_i = 2.5 h0", "I.4.2, Figs. I.12-I.15",
             "ring_collapse", (384, 128), 1.67, 0.1,
             note="dx 1.56 mm: 360x120 (1.67 mm) stops the multigrid at 45x15"),
    CaseInfo("C4", "2D subaerial collapse (Balmforth & Kerswell 2005), smooth base", "II.3, Table II.1, Figs. II.8, II.16-II.21",
             "balmforth_kerswell", (288, 112), 1.7, 0.1),
    CaseInfo("C5", "subaqueous collapse, dense and loose (Rondon et al. 2011)", "II.4, Table II.2", None,
             note="not built yet: needs the two-phase grain / pore-fluid model (M3)"),
    CaseInfo("C6", "water-slide flume with 30 deg ramp (Bullard et al. 2019)", "III.3", None,
             note="not built yet: needs the k-epsilon model (M5) and the flume case"),
    CaseInfo("C7", "inlet-driven impulse waves, 112-run sweep", "III.4, Table III.5", None,
             note="not built yet: velocity inlets exist; the case, its gauges and the sweep do not"),
    CaseInfo("C8", "impulse-wave scaling relations", "III.20-III.25", None,
             note="not built yet: an analysis of C6 / C7 runs"),
    CaseInfo("dam_break", "water column collapsing in air (Martin & Moyce 1952, n^2 = 2)", "", "dam_break"),
    CaseInfo("viscous_slump", "nu = 1 m2/s block spreading in air (dynamic viscosity contrast ~1e8)", "", "viscous_slump"),
    CaseInfo("bagnold", "steady mu(I) flow down a periodic incline (Bagnold profile)", "",
             "incline_bagnold"),
    CaseInfo("oblique_bagnold", "the Bagnold layer on a cut-cell wall at 35 deg to the grid (regularised mu(I))", "",
             "oblique_bagnold"),
    CaseInfo("roll_waves", "long surface waves on a mu(I) layer down a periodic incline, air above", "",
             "roll_waves"),
)}


def get(case_id: str) -> CaseInfo:
    """The case named ``case_id`` (its id or its example's file stem; case-insensitive)."""
    key = case_id.strip().lower()
    for c in CASES.values():
        if key in (c.id.lower(), (c.example or "").lower(), (c.example or "").lower() + ".toml"):
            return c
    raise CaseError.make("case", "unknown case", case_id, ", ".join(CASES))


def example_path(case_id: str) -> Path:
    """The shipped example file of a built case."""
    c = get(case_id)
    if not c.built:
        raise CaseError.make("case", f"{c.id} is {c.note}", case_id,
                             ", ".join(k for k, v in CASES.items() if v.built))
    return examples_dir() / f"{c.example}.toml"


def build(case_id: str, resolution: str = "example", overrides: Sequence[str] = ()) -> Case:
    """The validated Case of ``case_id``: the example as shipped, or on the thesis' grid
    (``resolution="thesis"``); ``overrides`` as ``slidewave run --set`` takes them, applied last."""
    if resolution not in RESOLUTIONS:
        raise CaseError.make("resolution", "unknown resolution", resolution, " or ".join(RESOLUTIONS))
    c = get(case_id)
    path = example_path(case_id)
    ov = []
    if resolution == "thesis":
        if c.thesis_cells is None:
            raise CaseError.make("resolution", f"{c.id} has no thesis resolution", resolution, "example")
        ov.append(f"domain.cells=[{','.join(map(str, c.thesis_cells))}]")
    return load_case(path, ov + list(overrides))
