"""A sweep's cases: the swept parameters, their cross product, and each case as a ``track`` argv."""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..control.feasibility import check_feasibility_options
from ..errors import NonholoError, OptionError, SweepError
from ..sim.tuning import settling_time

__all__ = ["SweepParameter", "PARAMETERS", "Case", "CaseOutcome", "parse_values", "parse_grid", "random_offsets",
           "parse_random_offsets", "RANDOM_PREFIX", "cross_product",
           "case_argv", "track_parser", "parse_case", "check_cases", "run_case", "run_case_on_one_thread"]


@dataclass(frozen=True)
class SweepParameter:
    """One swept parameter: its CSV column, the sweep's option, the track option it is passed to.

    ``size``: numbers per value (1: a scalar; 3: an offset; None: one or more, e.g. poles). Values of
    scalars are separated by ``,``, values of vectors by ``;`` (their numbers by ``,``).
    """

    name: str
    option: str
    track_flag: str
    size: int | None
    meaning: str
    example: str
    required: bool = False

    @property
    def separator(self) -> str:
        return "," if self.size == 1 else ";"

    def text(self, value: tuple[float, ...]) -> str:
        """CSV cell and track argument text of one value: its numbers by ``repr``, comma-separated."""
        return ",".join(repr(float(x)) for x in value)

    def argv(self, value: tuple[float, ...]) -> str:
        """The track argument: ``FLAG=VALUE`` (one token, so values starting with '-' need no care)."""
        return f"{self.track_flag}={self.text(value)}"


#: THE table of swept parameters: CSV column -> sweep option -> track option. A row here is all a
#: new swept parameter needs (the CLI builds its options from it).
PARAMETERS: dict[str, SweepParameter] = {p.name: p for p in (
    SweepParameter("offset", "--offsets", "--offset", 3,
                   "start offsets dx,dy,dth (m, m, rad), or random:N:RADIUS (N starts uniform in a disc, any "
                   "heading, from --seed)",
                   "0,0.5,0.3;0,-0.5,0", required=True),
    SweepParameter("kz", "--kz", "--kz", 1, "backstepping gains Kz (1/s)", "5,10"),
    SweepParameter("poles", "--poles", "--poles", None, "Sigma2 pole sets (s-time)", "-1.5,-1.5;-2,-2"),
    SweepParameter("friction", "--friction", "--friction", 1, "friction coefficients mu", "0.4,0.8"),
    SweepParameter("plant_mass_scale", "--plant-mass-scale", "--plant-mass-scale", 1,
                   "plant mass scales (plant's masses / model's)", "0.9,1.1"),
)}


def _unknown(name: str) -> SweepError:
    return SweepError(f"unknown sweep parameter {name!r}; the sweep varies "
                      + ", ".join(f"{p.name} ({p.option})" for p in PARAMETERS.values()), parameter=name)


def parse_values(name: str, text: str) -> list[tuple[float, ...]]:
    """The values of one swept parameter from its list text (e.g. ``"0,0.5,0.3;0,-0.5,0"`` for offsets).

    Returns
    -------
    list of tuple of float
        One tuple per value, in the order given (scalars are 1-tuples).

    Raises
    ------
    SweepError
        Unknown parameter, empty list or item, not numbers, wrong count of numbers, a value given twice.
    """
    if name not in PARAMETERS:
        raise _unknown(name)
    p = PARAMETERS[name]
    hint = f"give {p.meaning} separated by {p.separator!r}, e.g. {p.option} \"{p.example}\""
    if not text or not text.strip():
        raise SweepError(f"{p.option}: empty list; {hint}", parameter=name, value=text)
    values: list[tuple[float, ...]] = []
    for item in text.split(p.separator):
        parts = [s.strip() for s in item.split(",")] if p.size != 1 else [item.strip()]
        if not all(parts):
            raise SweepError(f"{p.option}: empty item in {text!r}; {hint}", parameter=name, value=text)
        try:
            value = tuple(float(s) for s in parts)
        except ValueError:
            raise SweepError(f"{p.option}: {item.strip()!r} is not numbers; {hint}", parameter=name,
                             value=item.strip()) from None
        if p.size is not None and len(value) != p.size:
            raise SweepError(f"{p.option}: {item.strip()!r} has {len(value)} numbers, a value needs {p.size}; "
                             f"{hint}", parameter=name, value=value)
        if value in values:
            raise SweepError(f"{p.option}: {p.text(value)} given twice; each case must be unique",
                             parameter=name, value=value)
        values.append(value)
    return values


#: ``--offsets random:N:RADIUS``: N starts drawn from a seed (:func:`random_offsets`).
RANDOM_PREFIX = "random:"


def random_offsets(n: int, radius: float, seed: int = 0) -> list[tuple[float, float, float]]:
    """n start offsets (dx m, dy m, dth rad): position uniform in the disc of ``radius`` m, heading uniform in
    [-pi, pi).

    Drawn from ``numpy.random.default_rng(seed)`` in three draws of n: u, then phi, then the heading;
    (dx, dy) = radius sqrt(u) (cos phi, sin phi) (uniform in area).
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 1.0, n)
    phi = rng.uniform(0.0, 2 * np.pi, n)
    th = rng.uniform(-np.pi, np.pi, n)
    rho = radius * np.sqrt(u)
    return [(float(a), float(b), float(c)) for a, b, c in zip(rho * np.cos(phi), rho * np.sin(phi), th)]


def parse_random_offsets(text: str, seed: int = 0) -> list[tuple[float, ...]]:
    """The offsets of ``random:N:RADIUS`` (:func:`random_offsets` with ``seed``).

    Raises
    ------
    SweepError
        Not ``random:N:RADIUS`` with a whole N >= 1 and a finite RADIUS > 0.
    """
    hint = 'give --offsets random:N:RADIUS, e.g. "random:30:3" (30 starts within 3 m, any heading)'
    parts = text[len(RANDOM_PREFIX):].split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        n, radius = int(parts[0]), float(parts[1])
    except ValueError:
        raise SweepError(f"--offsets: {text!r} is not random:N:RADIUS; {hint}", parameter="offset",
                         value=text) from None
    if n < 1 or not (math.isfinite(radius) and radius > 0):
        raise SweepError(f"--offsets: {text!r} needs N >= 1 starts and a radius > 0 m; {hint}", parameter="offset",
                         value=text)
    return random_offsets(n, radius, seed)


def parse_grid(texts: Mapping[str, str], seed: int = 0) -> dict[str, list[tuple[float, ...]]]:
    """``{name: list text}`` -> ``{name: values}`` (:func:`parse_values`), in the table's order; offsets given as
    ``random:N:RADIUS`` are drawn from ``seed`` (:func:`parse_random_offsets`)."""
    for name in texts:
        if name not in PARAMETERS:
            raise _unknown(name)
    return {name: parse_random_offsets(texts[name], seed) if name == "offset" and texts[name].startswith(RANDOM_PREFIX)
            else parse_values(name, texts[name]) for name in PARAMETERS if name in texts}


@dataclass(frozen=True)
class Case:
    """One case of a sweep: its index, its swept values (table order) and its ``track`` argv."""

    index: int
    values: dict[str, tuple[float, ...]]
    argv: tuple[str, ...]

    def texts(self) -> dict[str, str]:
        """The swept values as their CSV cells."""
        return {name: PARAMETERS[name].text(v) for name, v in self.values.items()}


def case_argv(base_argv: Sequence[str], values: Mapping[str, tuple[float, ...]]) -> list[str]:
    """The ``track`` argv of a case: ``base_argv`` then ``FLAG=VALUE`` per swept parameter."""
    return [*base_argv, *(PARAMETERS[name].argv(v) for name, v in values.items())]


def _flag_of(token: str) -> str:
    return token.split("=", 1)[0]


def cross_product(base_argv: Sequence[str], grid: Mapping[str, Sequence[tuple[float, ...]]]) -> list[Case]:
    """The cases of a sweep: every combination of the grid's values (last parameter fastest).

    Parameters
    ----------
    base_argv : sequence of str
        ``track`` arguments shared by every case (none of them a swept parameter's option).
    grid : mapping
        Parameter name (a key of :data:`PARAMETERS`) -> its values (:func:`parse_values`).

    Raises
    ------
    SweepError
        Unknown parameter, a required one missing (offset), an empty list, a duplicate value, or a
        swept option also in ``base_argv``.
    """
    for name in grid:
        if name not in PARAMETERS:
            raise _unknown(name)
    for p in PARAMETERS.values():
        if p.required and p.name not in grid:
            raise SweepError(f"the sweep needs {p.option} ({p.meaning}), e.g. {p.option} \"{p.example}\"",
                             parameter=p.name)
    names = [n for n in PARAMETERS if n in grid]
    for name in names:
        vals = list(grid[name])
        p = PARAMETERS[name]
        if not vals:
            raise SweepError(f"{p.option}: empty list, e.g. {p.option} \"{p.example}\"", parameter=name)
        if len(set(vals)) != len(vals):
            raise SweepError(f"{p.option}: a value given twice; each case must be unique", parameter=name)
    swept = {PARAMETERS[n].track_flag for n in names}
    clash = sorted({_flag_of(t) for t in base_argv} & swept)
    if clash:
        raise SweepError(f"{', '.join(clash)} is swept: give it as a list of the sweep, not as a fixed option",
                         option=", ".join(clash))
    combos = itertools.product(*(tuple(tuple(map(float, v)) for v in grid[n]) for n in names))
    return [Case(i, dict(zip(names, combo)), tuple(case_argv(base_argv, dict(zip(names, combo)))))
            for i, combo in enumerate(combos)]


class _StrictParser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting, and takes no abbreviations (a case's argv is exact)."""

    def __init__(self, *args, **kwargs):
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise SweepError(f"track: {message}")


def track_parser() -> argparse.ArgumentParser:
    """The real ``nonholo-pin track`` parser (built fresh: nothing shared between cases), raising
    :class:`SweepError` instead of exiting."""
    from .options import add_robot_options
    from .track import add_track_parser

    sub = _StrictParser(prog="nonholo-pin").add_subparsers()
    add_track_parser(sub, add_robot_options)
    return sub.choices["track"]


def parse_case(argv: Sequence[str]) -> argparse.Namespace:
    """The track namespace of a case's argv.

    Raises
    ------
    SweepError
        The track parser rejects the argv, or lacks an option (a swept parameter's option that this
        version of ``track`` does not have is named as such).
    """
    args, extra = track_parser().parse_known_args(list(argv))
    if extra:
        by_flag = {p.track_flag: p for p in PARAMETERS.values()}
        for flag in map(_flag_of, extra):
            if flag in by_flag:
                p = by_flag[flag]
                raise SweepError(f"{p.option}: the track command of this nonholo_pin has no option {flag}, so "
                                 f"the sweep cannot vary {p.name}; drop {p.option} or update nonholo_pin",
                                 option=flag, parameter=p.name)
        raise SweepError(f"track does not accept {' '.join(extra)}", option=_flag_of(extra[0]), value=list(extra))
    return args


def _track_options(argv: Sequence[str]) -> dict:
    """What a case's argv means to track: its parsed options (``--duration 1`` and ``--duration=1.0`` alike)."""
    return {k: v for k, v in sorted(vars(parse_case(argv)).items()) if not callable(v)}


def check_cases(cases: Sequence[Case]) -> list[dict]:
    """Parse every case with the track parser before anything runs; returns each case's track options.

    Raises
    ------
    SweepError
        No cases, or a case the track parser refuses (the message names the case).
    """
    if not cases:
        raise SweepError("the sweep has no cases")
    options = []
    for case in cases:
        try:
            opts = _track_options(case.argv)
        except SweepError as exc:
            raise SweepError(f"case {case.index}: {exc}", **{**exc.data(), "case": case.index}) from None
        try:  # checked before anything runs, as track checks them (else every case would fail on its own)
            check_feasibility_options(opts["feasibility"], opts["friction_margin"], opts["normal_floor"])
        except OptionError as exc:
            d = exc.data()
            raise SweepError(f"case {case.index}: {exc}", option=d.get("option"), value=d.get("value"),
                             case=case.index) from None
        options.append(opts)
    return options


@dataclass
class CaseOutcome:
    """What a case's run gave: its summary and settling time, or the error that stopped it."""

    summary: dict | None
    settling_time_s: float | None
    error: str | None = None
    arrays: dict | None = field(default=None, repr=False)


def run_case(argv: Sequence[str], settle_tol_m: float = 1e-3, keep_arrays: bool = False) -> CaseOutcome:
    """Run one case as ``nonholo-pin track`` runs ``argv`` (this is what a worker executes).

    Any exception of the run becomes the outcome's ``error`` (the library's own message, or the
    exception's type and message for anything else): a sweep goes on past a failing case.
    ``settle_tol_m``: position-error tolerance (m) of the settling time. ``keep_arrays``: also return
    the run's arrays (to save ``run.npz``).
    """
    from .track import run_from_args

    try:
        run = run_from_args(parse_case(argv))
    except NonholoError as exc:
        return CaseOutcome(None, None, str(exc))
    except Exception as exc:  # noqa: BLE001 - a case's failure is its row, whatever raised it
        return CaseOutcome(None, None, f"{type(exc).__name__}: {exc}")
    settle = settling_time(run.arrays["t"], run.arrays["position_error"], settle_tol_m)
    return CaseOutcome(run.summary, settle, None, run.arrays if keep_arrays else None)


def run_case_on_one_thread(argv: Sequence[str], settle_tol_m: float = 1e-3, keep_arrays: bool = False) -> CaseOutcome:
    """:func:`run_case` with the BLAS and OpenMP pools limited to one thread in the thread that runs it (what a
    Dask worker executes; threadpoolctl where installed, else :func:`run_case` as it is)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # a worker of another installation: its environment sets the thread counts
        return run_case(argv, settle_tol_m, keep_arrays)
    with threadpool_limits(limits=1):
        return run_case(argv, settle_tol_m, keep_arrays)


