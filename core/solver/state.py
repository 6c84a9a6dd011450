"""The solver's frozen state: what is fixed for a solve (:class:`Setup`) and what each stage
changes (:class:`State`), plus the set-up stage that samples and indexes both frames."""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from time import perf_counter, process_time

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..drawing import Drawing
from ..errors import ToonrigError
from ..geometry import Array
from ..sampling import Samples, sample_within_budget
from . import candidates as cand
from .distance import NearestField, build_field
from .elastic import ordered_strokes
from .neighbors import context_strokes, neighbor_edges, strokes
from .repair import contact_pairs
from .scale import Normalization, shared_normalization

IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Setup:
    """Everything fixed for one solve: samples, normalisation, neighbour graphs, fields.

    Attributes
    ----------
    ref_samples, def_samples : Samples
        Samples of the two frames (root user space), ``n`` and ``m`` of them.
    per_curve : int
        Samples per curve actually used.
    norm : Normalization
        The shared scaling to solver units.
    p, v : (n, 2) float64
        Reference samples (units) and unit tangents.
    q, u : (m, 2) float64
        Deformed samples (units) and unit tangents.
    ref_edges, def_edges : (E, 2) int64
        Neighbour graphs of eq. 4.5 within each frame.
    ref_strokes : (n,) int64
        Stroke (connected curves) of each reference sample.
    ref_field, def_field : NearestField
        Nearest-point fields of each frame's curves.
    p_desc, q_desc : (n, D), (m, D) float32
        Each sample's own shape context.
    touch : float
        Contact radius (units).
    contacts : (K, 2) int64
        Pairs of reference samples on different curves within ``touch`` (and, with labels
        below the curve, consecutive samples of one curve).
    contact_mid : (K, 2) float64
        Their midpoints.
    n_ref_curves, n_def_curves : int
    ref_filled, def_filled : (n,), (m,) bool
        Whether each sample's element is painted with a fill (a cut-out shape, not line art).
    """

    ref_samples: Samples
    def_samples: Samples
    per_curve: int
    norm: Normalization
    p: Array
    v: Array
    q: Array
    u: Array
    ref_edges: IntArray
    def_edges: IntArray
    ref_strokes: IntArray
    ref_field: NearestField
    def_field: NearestField
    p_desc: NDArray[np.float32]
    q_desc: NDArray[np.float32]
    touch: float
    contacts: IntArray
    contact_mid: Array
    n_ref_curves: int
    n_def_curves: int
    ref_filled: NDArray[np.bool_]
    def_filled: NDArray[np.bool_]

    @property
    def n(self) -> int:
        """Reference samples."""
        return int(self.p.shape[0])

    @cached_property
    def paths(self) -> tuple[list[tuple[IntArray, bool]], list[tuple[IntArray, bool]]]:
        """The simple strokes of each frame, samples in order (:func:`.elastic.ordered_strokes`;
        computed once, for the elastic targets of every iteration)."""
        return (ordered_strokes(self.n, self.ref_edges, self.ref_strokes),
                ordered_strokes(self.m, self.def_edges))

    @cached_property
    def branches(self) -> tuple[list[tuple[IntArray, bool]], list[tuple[IntArray, bool]]]:
        """The runs between junctions of each frame's branching strokes, samples in order
        (``ordered_strokes(..., split=True)``; ``Config.elastic_branches``)."""
        return (ordered_strokes(self.n, self.ref_edges, split=True),
                ordered_strokes(self.m, self.def_edges, split=True))

    @property
    def m(self) -> int:
        """Deformed samples."""
        return int(self.q.shape[0])


@dataclass(frozen=True, eq=False)
class State:
    """What the stages of one iteration pass on (each stage returns a new one).

    Attributes
    ----------
    pool : Candidates
        The labels in play.
    ref_ids, def_ids : (n,), (m,) int64
        Label (index into ``pool``) of each sample, ``-1`` before any labelling.
    handles : (H, 2, 3) float64
        Re-fitted handles (units), once a re-fit ran.
    energies : tuple of float
        Bidirectional energy per finished iteration.
    d_fwd, d_rev : (n, L), (m, L) float64 or None
        Data costs of the forward and reverse labellings of this iteration.
    fwd_labels, rev_labels : (n,), (m,) int64 or None
        Their labellings.
    initial_costs : (n, L0) float64 or None
        Forward data costs of the initial pool (kept from the first iteration): which of its
        labels to put back (``stages.next_pool``).
    """

    pool: cand.Candidates
    ref_ids: IntArray
    def_ids: IntArray
    handles: Array = field(default_factory=lambda: np.zeros((0, 2, 3)))
    energies: tuple[float, ...] = ()
    d_fwd: Array | None = None
    d_rev: Array | None = None
    fwd_labels: IntArray | None = None
    rev_labels: IntArray | None = None
    initial_costs: Array | None = None

    def but(self, **changes) -> State:  # type: ignore[no-untyped-def]
        """A copy with some fields changed."""
        return replace(self, **changes)


class Clock:
    """Seconds per stage name, summed over iterations (wall ``timings``, CPU ``cpu``)."""

    def __init__(self) -> None:
        self.start = perf_counter()
        self.last = self.start
        self.last_cpu = process_time()
        self.timings: dict[str, float] = {}
        self.cpu: dict[str, float] = {}

    def tick(self, stage: str) -> None:
        """Charge the time since the last tick to ``stage``."""
        now, cpu = perf_counter(), process_time()
        self.timings[stage] = self.timings.get(stage, 0.0) + now - self.last
        self.cpu[stage] = self.cpu.get(stage, 0.0) + cpu - self.last_cpu
        self.last, self.last_cpu = now, cpu

    def elapsed(self) -> float:
        """Seconds since the solve started."""
        return perf_counter() - self.start


def stopped(cancel: threading.Event | None) -> bool:
    """Whether a cancel was asked for."""
    return cancel is not None and cancel.is_set()


def contact_radius(points: Array, curve: IntArray, config: Config) -> float:
    """How close samples of two clusters must be to touch (units).

    ``joint_radius``, or more where the samples lie farther apart than that along their curves
    (few samples on long curves): ``joint_spacing`` times the median spacing.
    """
    same = curve[1:] == curve[:-1]
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)[same]
    spacing = float(np.median(steps)) if steps.size else 0.0
    return max(config.joint_radius, config.joint_spacing * spacing)


def prepare(reference: Drawing, deformed: Drawing, config: Config,
            samples: tuple[Samples, Samples, int] | None = None,
            norm: Normalization | None = None) -> Setup:
    """Stage 2-3 and the fixed indexes: sample both frames (within the sample budget), scale
    them to solver units, build the neighbour graphs (eq. 4.5), nearest-point fields and shape
    contexts, and the reference's contact pairs.

    ``samples`` (reference samples, deformed samples, samples per curve) and ``norm`` replace
    the sampling and the normalisation (the coarse solve of :mod:`.coarse`: a subset of the
    full samples in the full solve's units)."""
    for drawing in (reference, deformed):
        if drawing.n_curves == 0:
            raise ToonrigError(f"{drawing.name}: no curves to solve with")
    ref_s, def_s, per_curve = (sample_within_budget(reference, deformed, config)
                               if samples is None else samples)
    if norm is None:
        norm = shared_normalization(ref_s.xy, config.scale_size)
    p, v = norm.to_units(ref_s.xy), ref_s.tangent
    q, u = norm.to_units(def_s.xy), def_s.tangent
    ref_curves = norm.to_units(reference.curves)
    def_curves = norm.to_units(deformed.curves)
    n = p.shape[0]
    ref_edges = neighbor_edges(ref_s, ref_curves, config.endpoint_tolerance)
    def_edges = neighbor_edges(def_s, def_curves, config.endpoint_tolerance)

    def stroke_of(drawing: Drawing, curves: Array) -> IntArray | None:
        if not config.stroke_contexts:
            return None
        return context_strokes(curves, drawing.subpath_start,
                               drawing.subpath_closed & config.outline_contexts,
                               config.endpoint_tolerance)

    def_field = build_field(def_curves, q, u, config, stroke_of(deformed, def_curves), def_s.curve)
    ref_field = build_field(ref_curves, p, v, config, stroke_of(reference, ref_curves),
                            ref_s.curve)
    touch = contact_radius(p, ref_s.curve, config)
    contacts, contact_mid = contact_pairs(p, ref_s.curve, touch)
    setup = Setup(
        ref_samples=ref_s, def_samples=def_s, per_curve=per_curve, norm=norm, p=p, v=v, q=q,
        u=u, ref_edges=ref_edges, def_edges=def_edges, ref_strokes=strokes(ref_edges, n),
        ref_field=ref_field, def_field=def_field,
        p_desc=ref_field.descriptors[:n],  # each sample's own context, along its tangent
        q_desc=def_field.descriptors[: q.shape[0]], touch=touch, contacts=contacts,
        contact_mid=contact_mid, n_ref_curves=reference.n_curves,
        n_def_curves=deformed.n_curves,
        ref_filled=filled_curves(reference)[ref_s.curve],
        def_filled=filled_curves(deformed)[def_s.curve])
    return setup if config.curve_level_clusters else below_the_curve(setup)


def filled_curves(drawing: Drawing) -> NDArray[np.bool_]:
    """``(n,)`` whether each curve's element is painted with a fill: not a ``<line>``,
    ``fill`` not ``none`` or ``transparent`` (SVG's default fill is black, so an open path
    without ``fill="none"`` is drawn filled and counts) and ``fill-opacity`` (a number or a
    percentage; unreadable counts as opaque) and ``opacity`` above 0."""
    def visible(value: str) -> bool:
        text = value.strip()
        try:
            return (float(text[:-1]) / 100.0 if text.endswith("%") else float(text)) > 0.0
        except ValueError:
            return True

    def painted(tag: str, style: Mapping[str, str]) -> bool:
        if tag == "line":  # a line has no inside to fill
            return False
        paint = style.get("fill", "black").strip().lower()
        return (paint not in ("none", "transparent") and visible(style.get("fill-opacity", "1"))
                and visible(style.get("opacity", "1")))

    element = np.array([painted(e.tag, e.style) for e in drawing.elements], dtype=bool)
    return element[drawing.curve_element] if element.size else np.zeros(drawing.n_curves, bool)


def below_the_curve(setup: Setup) -> Setup:
    """``setup`` for labels below the curve: handles may meet inside a curve, so consecutive
    samples of a curve are contacts too (the handle tree and the joint repair count them)."""
    curve = setup.ref_samples.curve
    edges = setup.ref_edges
    along = edges[curve[edges[:, 0]] == curve[edges[:, 1]]]
    return replace(setup, contacts=np.concatenate([setup.contacts, along]),
                   contact_mid=np.concatenate([setup.contact_mid,
                                               0.5 * (setup.p[along[:, 0]]
                                                      + setup.p[along[:, 1]])]))
