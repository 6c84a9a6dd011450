"""Stages 8-9: alpha-expansion with Potts neighbour weights and label costs (eqs. 4.1-4.9).

Two backends minimise the same :func:`energy` (``Config.graphcut_backend``, docs/solver.md):

* ``"gco"``: the ``gco`` package (GCO v3, Veksler & Delong; its C++ code is licensed for research
  use only): ``GCOGeneralGraph`` with per-edge Potts weights from ``set_neighbors`` and one cost
  per label in use (Delong et al. 2012). The pitfalls measured on this stack (DESIGN): expansion
  is always run with a finite cycle cap (it can loop on real-valued energies), and labels are
  read with ``get_label``. On big problems the cycles after the first skip the labels whose
  move a lower bound proves cannot lower the energy (``Config.cut_skip``, default;
  :mod:`.graphcut_skip`): the labellings of plain cycles, from fewer moves. Or, as an option
  (``Config.cut_shortlist``), one cycle runs over each site's cheapest labels, then only the
  labels a lower bound says could lower the energy (:mod:`.graphcut_shortlist`; other
  labellings).
* ``"maxflow"``: :mod:`.graphcut_maxflow`, the same moves on SciPy's max-flow (BSD licence).
* ``"auto"`` (default): gco when it can be imported, else maxflow (:func:`resolve_backend` says
  so in one line).
"""

from __future__ import annotations

import hashlib
import importlib
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import ToonrigError
from ..geometry import Array
from .graphcut_shortlist import Certificate, big_problem
from .graphcut_shortlist import shortlist as short_labels
from .graphcut_skip import TreeBounds


@dataclass(frozen=True, eq=False)
class Labelling:
    """Result of one optimisation.

    Attributes
    ----------
    labels : (S,) int64
        Label (column of the data-cost matrix) per site.
    energy : float
        Total energy (data + smoothness + label cost).
    cancelled : bool
        The run stopped early because cancel was set (labels are the best so far).
    """

    labels: NDArray[np.int64]
    energy: float
    cancelled: bool = False


def energy(
    data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
    labels: NDArray[np.int64],
) -> float:
    """Evaluate E = Σ D(s, l_s) + Σ_edges w [l_a ≠ l_b] + label_cost · #labels used."""
    d = float(data[np.arange(data.shape[0]), labels].sum())
    s = float(weights[labels[edges[:, 0]] != labels[edges[:, 1]]].sum()) if edges.size else 0.0
    return d + s + label_cost * np.unique(labels).size


#: Values of ``Config.graphcut_backend``.
BACKENDS = ("auto", "gco", "maxflow")


class BackendUnavailable(ToonrigError):
    """The graph-cut backend asked for cannot be imported (the message says what to install)."""


def gco_available() -> bool:
    """Whether the ``gco`` package imports (its compiled extension included)."""
    try:
        importlib.import_module("gco")
    except ImportError:
        return False
    return True


def resolve_backend(name: str) -> tuple[str, str | None]:
    """The backend that ``name`` runs, and a one-line note when ``"auto"`` fell back.

    Raises
    ------
    BackendUnavailable
        ``name`` is ``"gco"`` and gco cannot be imported.
    ValueError
        ``name`` is not one of :data:`BACKENDS`.
    """
    if name not in BACKENDS:
        raise ValueError(f"graphcut_backend must be one of {', '.join(BACKENDS)}, not {name!r}")
    if name == "maxflow":
        return "maxflow", None
    if gco_available():
        return "gco", None
    if name == "gco":
        raise BackendUnavailable(
            "graphcut_backend=gco but the gco package is not installed "
            "(pip install gco; research-only licence): use graphcut_backend=maxflow or auto")
    return "maxflow", ("gco is not installed: labelling with the permissive max-flow backend "
                       "(graphcut_backend=maxflow)")


def expand(
    data: Array,
    edges: NDArray[np.int64],
    weights: Array,
    label_cost: float,
    max_cycles: int,
    cancel=None,
    *,
    backend: str = "auto",
    shortlist: int = 0,
    skip: bool = False,
) -> Labelling:
    """Minimise the multi-label energy by alpha-expansion.

    Parameters
    ----------
    data : (S, L) float64
        Data cost of each label at each site.
    edges : (E, 2) int64
        Undirected neighbour pairs, each listed once.
    weights : (E,) float64
        Potts weight of each edge (paid when its sites take different labels).
    label_cost : float
        Cost of each label in use.
    max_cycles : int
        Cap on expansion cycles (each cycle tries every label once).
    cancel : threading.Event, optional
        Checked between expansion moves (gco: before each label's move; maxflow: between
        cuts).
    backend : {"auto", "gco", "maxflow"}
        Which implementation (:func:`resolve_backend`).
    shortlist : int
        gco: expand first only the labels among the ``shortlist`` cheapest at some site, then
        certify the rest by a bound (:mod:`.graphcut_shortlist`); 0 tries every label in
        every cycle.
    skip : bool
        gco, big problems, no short list: after the first cycle, skip each label whose
        expansion move the forest bound proves cannot lower the energy (the same labellings
        as plain cycles, from fewer moves; :func:`_skipping_cycles`).

    Raises
    ------
    BackendUnavailable
        ``backend="gco"`` and gco is not installed.
    """
    sites, n_labels = data.shape
    if n_labels == 1 or sites == 0:
        labels = np.zeros(sites, dtype=np.int64)
        return Labelling(labels, energy(data, edges, weights, label_cost, labels))
    if resolve_backend(backend)[0] == "maxflow":
        from .graphcut_maxflow import expand_maxflow

        labels, _, cancelled = expand_maxflow(data, edges, weights, label_cost, max_cycles,
                                              cancel)
        return Labelling(labels, energy(data, edges, weights, label_cost, labels), cancelled)
    return _expand_gco(data, edges, weights, label_cost, max_cycles, cancel, shortlist, skip)


@dataclass(frozen=True, eq=False)
class CutProblem:
    """One :func:`expand` call's inputs (see there), so a cut can be kept, looked up, or sent
    to another process (:mod:`.helper`) whole."""

    data: Array
    edges: NDArray[np.int64]
    weights: Array
    label_cost: float
    max_cycles: int
    backend: str = "auto"
    shortlist: int = 0
    skip: bool = False

    @cached_property
    def digest(self) -> bytes:
        """An exact key of every input (computed once): equal digests, the same cut."""
        digest = hashlib.blake2b(digest_size=20)
        for array in (self.data, self.edges, self.weights):
            digest.update(repr(array.shape).encode())
            digest.update(np.ascontiguousarray(array).tobytes())
        digest.update(repr((float(self.label_cost), int(self.max_cycles),
                            f"{self.backend}/{self.shortlist}/{self.skip}")).encode())
        return digest.digest()

    def solve(self, cancel=None) -> Labelling:
        """:func:`expand` of this problem."""
        return expand(self.data, self.edges, self.weights, self.label_cost, self.max_cycles,
                      cancel, backend=self.backend, shortlist=self.shortlist, skip=self.skip)


def _expand_gco(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
                max_cycles: int, cancel=None, shortlist: int = 0,
                skip: bool = False) -> Labelling:
    """:func:`expand` by the ``gco`` package (research-only licence)."""
    import gco  # local: keeps ``import toonrig.core`` light

    sites, n_labels = data.shape
    graph = gco.GCOGeneralGraph(sites, n_labels)
    costs = np.ascontiguousarray(data, dtype=np.float64)
    graph.set_data_cost(costs)
    for (a, b), w in zip(edges.tolist(), weights.tolist(), strict=True):
        graph.set_neighbors(a, b, w)
    if label_cost > 0.0:
        graph.set_label_cost(float(label_cost))
    # Start from the best label overall so the first expansions have a sensible base.
    start = int(np.argmin(data.sum(0)))
    for s in range(sites):
        graph.set_label(s, start)
    short = short_labels(data, shortlist, start)
    order = np.arange(n_labels)
    tried = Tried(graph, costs)
    if short is None and skip and big_problem(data):
        cancelled = (_cycles(graph, order, 1, cancel, tried)
                     or _skipping_cycles(graph, data, edges, weights, label_cost, max_cycles - 1,
                                         cancel, tried))
    elif short is None:
        cancelled = _cycles(graph, order, max_cycles, cancel, tried)
    else:  # one cycle over the short list, then only the labels that could still help
        cancelled = (_cycles(graph, short, 1, cancel, tried)
                     or _certify(graph, data, edges, weights, label_cost, max_cycles, cancel))
    labels = _read(graph, sites)
    return Labelling(labels, energy(data, edges, weights, label_cost, labels), cancelled)


def _read(graph, sites: int) -> NDArray[np.int64]:
    return np.fromiter(map(graph.get_label, range(sites)), dtype=np.int64, count=sites)


def _converged(current: float, previous: float) -> bool:
    return current >= previous - 1e-9 * max(1.0, abs(previous))


class Tried:
    """Which labels' expansion moves are known to change nothing *now*.

    gco's move is a function of the labelling (it builds the move's graph from the labels,
    cuts it, and applies the cut only if the energy drops), so a label whose move left the
    labelling as it was will leave it so again until some other move changes it. A cycle
    may skip such labels and make the same moves as trying them: the same labellings from
    fewer max-flows (the last cycle of a cut, which only confirms that nothing moves, is
    mostly skipped). ``alpha_expansion`` answers ``True`` for some moves that change no label
    (252 of 354 in boy.svg's later cycles: the max-flow's value rounds below the energy
    before), and some moves do change labels at an unchanged energy (sites trading labels of
    equal cost: the fish example has them), so a ``True`` that leaves the energy as it was
    is checked against the labels last read (the first such move after a change reads them
    and counts as unchanged, as before Round 10). Reading every label back site by site
    took 3 ms a check at 10,000 samples (2 s of a 22 s solve), so the check is cheaper and
    as exact: if the energy's three parts (data, smooth, label; sums gco computes in C) are
    unchanged too, a changed set of sites must trade costs that cancel, so one of them had a
    cost at ``alpha`` no higher than at its label (up to the sums' rounding); only those
    sites are read back.

    Parameters
    ----------
    graph : gco.GCOGeneralGraph
        With its starting labels set.
    data : (sites, labels) float64
        The graph's data costs.
    """

    def __init__(self, graph, data: Array) -> None:
        self.graph = graph
        self.data = data
        self.sites = int(graph.num_sites)
        self._labels: NDArray[np.int64] | None = _read(graph, self.sites)
        self._costs: Array | None = None  # each site's data cost at its label now
        self.energy = float(graph.energy)
        self.parts = _parts(graph)
        self.version = 0  # moves that changed the labelling so far
        self.unchanged_at = np.full(int(graph.num_labels), -1, np.int64)

    @property
    def labels(self) -> NDArray[np.int64]:
        """The labelling now (read from the graph once after each change)."""
        if self._labels is None:
            self._labels, self._costs = _read(self.graph, self.sites), None
        return self._labels

    def known(self, alpha: int) -> bool:
        """Whether ``alpha``'s move already left this very labelling unchanged."""
        return bool(self.unchanged_at[alpha] == self.version)

    def expand(self, alpha: int) -> bool:
        """``graph.alpha_expansion(alpha)``, noted; whether it changed the labelling.

        The energy is a function of the labels, so a new energy means new labels; a
        ``True`` at the same energy is checked (:meth:`_moved`)."""
        graph = self.graph
        if graph.alpha_expansion(alpha):
            energy, parts = float(graph.energy), _parts(graph)
            if energy != self.energy or parts != self.parts or self._moved(alpha):
                self.energy, self.parts, self._labels = energy, parts, None
                self.version += 1
                return True
        self.unchanged_at[alpha] = self.version
        return False

    def _moved(self, alpha: int) -> bool:
        """Whether a move to ``alpha`` that left the energy and its parts as they were
        relabelled a site: one whose cost at ``alpha`` is within the sums' rounding of, or
        below, its cost now (any set of sites whose changes cancel has one)."""
        if self._labels is None:  # not read since the last change: read now, count unchanged
            self._labels, self._costs = _read(self.graph, self.sites), None
            return False
        labels = self._labels
        if self._costs is None:
            self._costs = self.data[np.arange(self.sites), labels]
        slack = _TIE_ROUNDING * max(1.0, abs(self.parts[0]))
        sites = np.flatnonzero((self.data[:, alpha] <= self._costs + slack) & (labels != alpha))
        get = self.graph.get_label
        return any(get(s) == alpha for s in sites.tolist())


#: Relative rounding of gco's sums of float64 costs below which a set of changes may cancel
#: exactly (far above ``sites * 2**-52`` for any drawing).
_TIE_ROUNDING = 1e-9


def _parts(graph) -> tuple[float, float, float]:
    """The data, smooth and label sums of a gco graph's energy now."""
    return float(graph.data_energy), float(graph.smooth_energy), float(graph.label_energy)


def _cycles(graph, order: NDArray[np.int64], max_cycles: int, cancel, tried: Tried) -> bool:
    """Expansion cycles over the labels ``order`` until one lowers the energy no more (at
    most ``max_cycles``), each skipping the labels ``tried`` knows change nothing; whether
    cancel stopped them."""
    previous = np.inf
    for _ in range(max_cycles):
        # One cycle, label by label (what ``graph.expansion(1)`` does, with the same labels
        # and energies, tested): a cancel check and a progress heartbeat between expansions,
        # so a cycle over thousands of labels on a big drawing does not go silent (issue 16).
        for alpha in order.tolist():
            if tried.known(alpha):
                continue
            if cancel is not None and cancel.is_set():
                return True
            tried.expand(alpha)
        current = graph.energy
        if _converged(current, previous):
            break
        previous = current
    return False


def _skipping_cycles(graph, data: Array, edges: NDArray[np.int64], weights: Array,
                     label_cost: float, max_cycles: int, cancel, tried: Tried) -> bool:
    """The cycles after the first, as :func:`_cycles` over every label in order, but a label
    whose forest bound (:class:`.TreeBounds`) is not negative is skipped: its expansion
    cannot lower the energy, so gco would leave the labelling as it is (it applies a move
    only when the energy drops). After each move that changed the labelling, the bounds of
    the trees it touched are recomputed before the next label is judged. So the labellings
    are those of plain cycles (tested), from the few moves that can change them; whether
    cancel stopped it. Labels ``tried`` knows change nothing are skipped too."""
    n_labels = data.shape[1]
    labels = tried.labels
    bounds = TreeBounds(data, edges, weights, label_cost, labels, cancel)
    if bounds.cancelled:
        return True
    counts = np.bincount(labels, minlength=n_labels)
    previous = graph.energy
    stale = np.zeros(0, np.int64)  # trees whose bounds of labels already passed are old
    dirty = np.zeros(0, np.int64)  # trees the last move touched, not yet recomputed
    for cycle in range(max_cycles):
        if cycle > 0:  # the last label's move, too, loosened the bounds of its trees
            if bounds.update(labels, np.union1d(stale, dirty), 0, counts, cancel):
                return True
            stale = dirty = np.zeros(0, np.int64)
        for alpha in range(n_labels):
            if dirty.size:
                if bounds.update(labels, dirty, alpha, counts, cancel):
                    return True
                stale = np.union1d(stale, dirty)
                dirty = np.zeros(0, np.int64)
            if tried.known(alpha):
                continue
            if bounds.lower(alpha, counts) >= 0.0:  # no tolerance: ties are tried, as gco
                continue
            if cancel is not None and cancel.is_set():
                return True
            if tried.expand(alpha):
                before, labels = labels, tried.labels
                counts = np.bincount(labels, minlength=n_labels)
                dirty = bounds.moved(before, labels)
        current = graph.energy
        if _converged(current, previous):
            break
        previous = current
    return False


def _certify(graph, data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
             max_cycles: int, cancel) -> bool:
    """After the short list: expand the labels whose move could lower the energy by the
    forest bound, round after round until a round changes nothing (at most ``max_cycles``
    rounds); whether cancel stopped it. Then no label's expansion lowers the energy, as
    after plain cycles."""
    sites = data.shape[0]
    labels = _read(graph, sites)
    check = Certificate(data, edges, weights, label_cost, labels)
    for _ in range(max_cycles):
        current = graph.energy
        lower = check.bounds(labels)
        hopeful = np.flatnonzero(lower < -1e-9 * max(1.0, abs(current)))
        for alpha in hopeful.tolist():
            if cancel is not None and cancel.is_set():
                return True
            graph.alpha_expansion(alpha)
        if _converged(graph.energy, current):
            break
        labels = _read(graph, sites)
    return False
