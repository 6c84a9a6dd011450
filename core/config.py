"""The one frozen configuration object: every parameter and tolerance of the pipeline.

Stage code takes a :class:`Config` and reads its fields; it holds no numbers of its own.
Distances called "units" are in the solver's normalised space, where the reference drawing's
bounding-box diagonal is :attr:`Config.scale_size` (thesis section 4.3, "Uniform Scaling").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any


@dataclass(frozen=True)
class Config:
    """Every parameter of toonrig, with the thesis's values where it gives them.

    Attributes are grouped by pipeline stage; see ``docs/parameters.md`` for when to change them.
    """

    # --- 1. SVG import / export (core/svg/) ---------------------------------------------------
    #: Largest sweep of an elliptical arc covered by one cubic (degrees).
    svg_arc_max_degrees: float = 90.0
    #: A drawn element's CTM is refused as singular when |det| <= this * (largest entry)^2.
    svg_singular_tolerance: float = 1e-12
    #: Significant digits of coordinates written to SVG path data.
    svg_write_digits: int = 12
    #: On writing, a closed subpath whose end lies within this fraction of the drawing's extent
    #: of its start is closed exactly (so ``Z`` adds no segment when read back).
    svg_close_snap: float = 1e-9
    #: On writing, a shape or ``<use>`` whose curves moved rigidly within this fraction of the
    #: drawing's extent keeps its element (with the motion appended to its ``transform``), and
    #: an element that moved less than this is left untouched (docs/svg.md "Element kinds").
    svg_keep_tolerance: float = 1e-7
    #: Exported frames are widened (all alike) to hold the motion at this many times between
    #: the keys, so a limb swinging out of a tight canvas is not cut off (2: the keys only).
    motion_frames: int = 17
    #: In SVG/PNG/GIF frame exports, a posed curve that strays from its skinned stroke (the
    #: reference curve blended point by point by its samples' weights) by more than this
    #: fraction of the diagonal is cut into pieces that follow the bend (core/subdivide.py,
    #: docs/svg.md "Curves that bend") ...
    export_bend_tolerance: float = 0.005
    #: ... into at most this many pieces per curve (1: never cut).
    export_max_pieces: int = 8
    #: Significant digits of coordinates in Lottie and animated-SVG exports.
    animation_digits: int = 6
    #: An element is exported to Lottie as a rigid part (its handle's transform track) when
    #: its handle's rigid motion gives every frame's control points within this fraction of
    #: the reference viewBox's diagonal; otherwise as moving path vertices.
    animation_rigid_tolerance: float = 2.5e-4
    #: A Lottie transform track is written as its two key poses and the easing's Bezier when
    #: that reproduces every frame within this fraction of the diagonal (else a key per frame).
    animation_key_tolerance: float = 1e-5

    # --- 2. sampling (thesis 4.2) -------------------------------------------------------------
    #: Samples per curve (the thesis used 4-8); the most a curve gets when adaptive.
    samples_per_curve: int = 8
    #: Adapt the sample count to curve length: a curve gets between ``min_samples_per_curve`` and
    #: ``samples_per_curve`` samples, in proportion to its length relative to the median curve.
    adaptive_samples: bool = True
    #: The fewest samples a short curve gets when ``adaptive_samples``.
    min_samples_per_curve: int = 3
    #: Points used per curve to measure arc length before placing samples.
    arclength_resolution: int = 64

    # --- 3. scale (thesis 4.3) ----------------------------------------------------------------
    #: Diagonal of the reference drawing's bounding box after the shared uniform scaling.
    scale_size: float = 100.0

    # --- 4. candidates (thesis 4.4, Algorithms 2-3) -------------------------------------------
    #: Keep at most this many candidate transforms for the first iteration (the best explainers).
    max_candidates: int = 1000
    #: Candidates closer than these in rotation (rad) and translation (units) are merged.
    dedup_angle: float = 0.02
    #: Translation tolerance (units) of that merge.
    dedup_translation: float = 0.5
    #: Coarser cells for the kept candidates: one (the best) per cell survives pruning; the
    #: re-fit makes the survivors exact.
    coarse_angle: float = 0.05
    #: Translation size (units) of those coarse cells.
    coarse_translation: float = 1.5
    #: Points per reference sample considered as partners, chosen by local shape similarity.
    partners_per_sample: int = 128
    #: Shape-context partners from the exact n x 2m distance table while it has at most this
    #: many entries (the partners the quality benchmarks were tuned on); beyond, a k-d tree
    #: (linear growth, the same partners up to the order of ties).
    partner_table_budget: int = 20_000_000
    #: At most this many of the per-sample best candidates are kept, spread over the drawing
    #: (each sample's best motion, kept for a drawing of a few thousand samples, made the
    #: first iteration's labels grow with the drawing, and its cost with samples²).
    max_local_candidates: int = 2000
    #: Enumerate all (i, j, flip) pairs while 2·n·m stays under this; beyond it, partners are
    #: chosen by local shape descriptors.
    pair_budget: int = 100_000
    #: Radius (units) of the local shape context (a log-polar histogram of nearby curve length).
    descriptor_radius: float = 20.0
    #: Spacing (units) of the curve points the shape context counts.
    descriptor_spacing: float = 0.5
    #: Shape contexts that move rigidly with the drawing: count points of their own, the
    #: middle of every ``descriptor_spacing`` span of each curve, and bound their pair count
    #: stroke by stroke. Off (the default), they count every k-th point of the distance grid's
    #: points, which follow the frame's axis-aligned box: a copy turned 4 degrees has contexts
    #: 0.76 apart (L1, of 2) at the same samples. On measures worse on every quality benchmark
    #: so far (docs/solver.md, "Shape contexts that turn with the drawing"), because exact
    #: contexts tie where noisy ones did not; kept for the work that makes it pay.
    rigid_contexts: bool = False
    #: Count only the sample's own stroke (connected curves; a closed outline alone) in its
    #: shape context.
    stroke_contexts: bool = True
    #: ... where a closed outline is a stroke of its own (off: outlines that touch merge, as two
    #: touching filled shapes may in one key only; Kenney's mirrored arms need it on, and the
    #: 720-curve boy.svg solves 3x faster without).
    outline_contexts: bool = True
    #: Radial rings of the shape context.
    descriptor_rings: int = 3
    #: Angular sectors of the shape context (even, so reversing a tangent is a shift).
    descriptor_sectors: int = 8
    #: Reference samples used to rank candidates before pruning.
    score_points: int = 64
    #: Nearest reference samples on which a candidate's local support is measured.
    local_support: int = 12
    #: Array elements per vectorised chunk (bounds memory of the candidate stages).
    chunk_elements: int = 2_000_000
    #: Table entries per block of the compiled data costs, a cancel check and a progress
    #: event after each (or after each pair, with two threads): at 20,000 samples a block of
    #: ``chunk_elements`` took 0.8 s. Blocks never change a cost (each entry is computed alone).
    kernel_chunk_entries: int = 500_000

    # --- 5. data cost (eq. 4.3) ---------------------------------------------------------------
    #: Distances are truncated at this many units (robust cost; a wrong match costs at most this).
    data_cost_cap: float = 10.0
    #: Weight of the tangent disagreement term added to the distance (units per unit of 1-|cos|).
    tangent_weight: float = 2.0
    #: Weight of the shape-context disagreement (L1 of two histograms, 0..2) added to the cost.
    descriptor_weight: float = 5.0
    #: Most a sample's shape-context disagreement may count (L1, 0..2; 0: no cap, the
    #: default). Under articulation a context that straddles a joint disagrees at the true
    #: motion (the neighbouring part turned), and those samples pulled the labels onto slid
    #: or swapped places (docs/solver.md, "Session 18"). 0.6 helps drawings whose parts
    #: bend inside one outline (soft held out t = 1/2 1.48 -> 1.15 %, silhouettes 1.82 ->
    #: 0.85 %) but loses where only the contexts tell a symmetric part's ends apart
    #: (``turns.py`` held out 0.940 -> 0.911, tuning 0.958 -> 0.805), and one test leg's knee
    #: tears with it (``tools/bending_renders.py``).
    descriptor_cap: float = 0.0
    #: Resolution (cells along the longest side) of the distance field used for nearest points.
    distance_grid: int = 256
    #: Curves a match is scored against at each cell of that field: 1 (the default) is the
    #: nearest point of one curve only; above 1, also the nearest points of up to this many
    #: other curves near the cell, the cheapest of them counting. Where strokes overlap or run
    #: closer than a cell (a sprite's outline over its fill, boy.svg's hair) the one point is
    #: often another curve's, whose tangent and shape context do not match: at the exact true
    #: motion a quarter of Kenney's samples and 71 % of boy.svg's were scored so.
    overlap_owners: int = 1
    #: Nearest curve points searched per cell for those other curves.
    overlap_neighbours: int = 16
    #: Hard bound on the number of grid cells (memory).
    max_grid_cells: int = 4_000_000

    # --- 6-9. graph cuts (eqs. 4.1-4.9) -------------------------------------------------------
    smooth_weight: float = 10.0  # eq. 4.5, Potts weight between neighbours
    #: Eq. 4.9, within-frame neighbours (the thesis: 100).
    reliable_weight: float = 100.0
    #: ... between consecutive samples of ONE curve, with labels below the curve: a cheaper cut
    #: inside a stroke where the fit asks for it (see docs/solver.md, "Labels below the curve").
    along_weight: float = 20.0
    unreliable_weight: float = 10.0  # eq. 4.9, matched pairs across frames
    #: One-way labellings that keep joints closed (``core/solver/gapcut.py``): after each
    #: one-way cut, neighbours with different labels also pay this much per unit of
    #: distance between where their two handles take them (at most ``gap_cap`` units), and
    #: expansion moves lower that energy. 0 (default): Potts only. 4 mends look-alike parts
    #: laid on each other's places (a mirrored finger: soft held out t = 1/2 1.48 -> 1.23 %)
    #: but loses on cut-outs (``turns.py`` held out 0.940 -> 0.847) and costs time
    #: (docs/solver.md, "Session 17").
    gap_weight: float = 0.0
    #: ... the gap counted up to this many units (a truncated metric: each move stays one cut).
    gap_cap: float = 10.0
    #: ... labels tried besides those in use: the cheapest at the most samples.
    gap_candidates: int = 40
    #: ... most rounds of those moves per one-way cut.
    gap_cycles: int = 3
    #: Cost per label in use (Delong et al. 2012); sets how many handles come out.
    label_cost: float = 8.0
    #: Curves whose endpoints lie closer than this (units) are neighbours (and joints).
    endpoint_tolerance: float = 0.5
    #: Cap on alpha-expansion cycles (gco can loop forever on float energies); both backends.
    gco_max_cycles: int = 8
    #: Alpha-expansion backend: ``"gco"`` (research-only licence), ``"maxflow"`` (SciPy's
    #: max-flow, BSD; docs/solver.md) or ``"auto"`` (gco when installed, else maxflow).
    graphcut_backend: str = "auto"
    #: gco, cuts over 500 sites or more: the first expansion cycle tries only the labels among
    #: this many cheapest (data cost) at some sample; then only labels whose move a lower bound
    #: says could lower the energy are tried, until none can (docs/solver.md, "Round 4"). 0:
    #: every label in every cycle. Default 0 (off): the short list's other local minima lost
    #: quality on the in-betweens benchmark (``turns.py``, within 2 % at t = 1: tuning 0.902 ->
    #: 0.816, held out 0.920 -> 0.861), although it gives Kenney idle -> cheer the same
    #: labellings with its cuts 4x faster; ``--set cut_shortlist=1`` for big drawings (no
    #: need for speed alone: ``cut_skip`` keeps plain's labellings at half its cut time).
    cut_shortlist: int = 0
    #: gco, the same big cuts, no short list: after the first expansion cycle, skip each label
    #: whose move a lower bound (per neighbour-graph tree, recomputed where a move changed
    #: labels) proves cannot lower the energy. gco applies a move only when it lowers the
    #: energy, so the labellings are those of plain cycles, from about half the cut time on
    #: Kenney idle -> cheer (docs/solver.md, "Round 5"). False: every label in every cycle.
    cut_skip: bool = True
    #: Run each iteration's reverse cut in a helper process beside the forward one (both
    #: one-way cuts are independent; gco holds Python's lock, so threads cannot), on machines
    #: with 2 cores or more, a POSIX ``/dev/shm`` and for cuts of at least
    #: ``parallel_min_entries`` sites x labels (elsewhere: one process).
    #: The same labellings (``core/solver/helper.py``). The helper starts as a big solve
    #: begins and big tables travel through shared memory; on this 2-core machine, in pairs
    #: one after the other, boy.svg's whole ``toonrig rig`` took 12.8-15.0 -> 11.3-11.7 s and
    #: 10,000 samples 28-34 -> 22-23 s wall; Kenney's small cuts stay here (docs/solver.md
    #: "Round 8"). False: one process.
    parallel_cuts: bool = True
    #: A solve's first reverse cut goes to the helper if it has at least this many sites x
    #: labels (and the helper starts ahead when the first cut will be that big): the
    #: 26-curve character's cuts are ~40,000 entries, Kenney's first 2.3 M, boy.svg's 3.4 M,
    #: 10,000 samples' 5 M.
    parallel_min_entries: int = 3_000_000
    #: ... and a later one if the solve's last forward cut, scaled by entries, took at least
    #: this many seconds (a cut's cost is its sites, neighbours and moves, known best by
    #: timing one): Kenney's cuts take 0.05-0.2 s and gain nothing from the helper, boy.svg's
    #: 0.4-2 s.
    parallel_min_seconds: float = 0.25
    #: Threads for a big table of data costs (numba's kernels release Python's lock, so two
    #: cores fill it at once; the same costs, bit for bit). 1: this thread only.
    cost_threads: int = 2

    # --- 10-11. clusters, re-fit and iterations (4.7-4.8) -------------------------------------
    #: Iterations of the main loop (thesis 4.8 used 5).
    iterations: int = 5
    #: Random labels from the (pruned) initial pool put back each iteration (4.8 puts back "n",
    #: the number of samples, out of n^2; the pool here is already pruned to the useful ones).
    random_labels: int = 200
    #: Clusters with fewer samples than this are dissolved before re-fitting.
    min_cluster_size: int = 3
    #: Rounds of match -> Kabsch (ICP) when re-fitting each handle, on pairs from BOTH directions.
    refit_rounds: int = 3
    #: Data cost per unit of distance between where a label moves a reference sample and the
    #: sample's *elastic target*: the deformed point its stroke's turning signature matches
    #: it to (dynamic time warping along the long strokes, ``core/solver/elastic.py``;
    #: docs/solver.md, "Elastic targets along the strokes"). 0: off.
    elastic_weight: float = 1.0
    #: ... the distance counted at most this many units.
    elastic_cap: float = 5.0
    #: ... and the deformed strokes matched back onto the reference the same way (by the
    #: handles' inverses), their targets charged in the reverse labelling too.
    elastic_reverse: bool = True
    #: ... targets used from this iteration on (at least 1), each from the previous iteration's
    #: handles. Not used by coarse-to-fine solves (above ``coarse_samples``).
    elastic_after: int = 1
    #: ... strokes resampled every this many units of arc length for the warp.
    elastic_spacing: float = 1.0
    #: ... a stroke's bend at a point: the tangent's turn from this far behind to this far ahead.
    elastic_window: float = 3.0
    #: ... cost of each warp step that stretches or shrinks the stroke (radians of turn).
    elastic_step_penalty: float = 0.3
    #: ... a reference stroke gets targets only if at least this share of it lands nearest to
    #: one deformed stroke.
    elastic_min_share: float = 0.3
    #: ... the warp starts within this share of the deformed stroke of where the handles put
    #: the reference stroke's start.
    elastic_start_window: float = 0.1
    #: ... cost (radians of turn) of a match ``elastic_cap`` or more away from where the handles
    #: put the point (less in proportion): ties keep the handles' answer.
    elastic_prior: float = 0.1
    #: ... only strokes at least this long (units of arc length; the drawing's diagonal is
    #: ``scale_size``) get targets: a long outline bends, a small cut-out part moves rigidly.
    elastic_min_length: float = 150.0
    #: ... nor strokes whose bend varies along them less than this (standard deviation of the
    #: turn over ``elastic_window``, radians): a circle or a straight line matches anywhere.
    elastic_min_bend: float = 0.05
    #: ... branching strokes (three or more curves at a point: a stick figure's hips) cut at
    #: their junctions, each run between junctions (a *branch*) matched as a stroke of its own
    #: (docs/solver.md, "Branches and reverse targets").
    elastic_branches: bool = True
    #: ... and those of filled shapes (outlines of cut-out parts that meet at shared points):
    #: ``"forward"`` in the forward labelling only, ``"both"`` in the reverse one too,
    #: ``"off"`` never (only strokes without a fill, line art, get branch targets). In the
    #: reverse labelling they held Kenney's zombie's hands on their look-alikes' places.
    elastic_filled_branches: str = "forward"
    #: ... only branches at least this long (units of arc length) get targets: a line-art
    #: limb between junctions is short but bends (whole strokes: ``elastic_min_length``).
    elastic_min_branch_length: float = 25.0
    #: ... warp cells (reference points x deformed points, a loop's twice) per frame and
    #: iteration (strokes beyond it get no targets).
    elastic_cells: int = 4_000_000
    #: ... rigid fits of windows of samples onto their targets join the labels of each such
    #: iteration, one per this many covered samples (0: none).
    elastic_candidate_stride: int = 4
    #: ... round samples whose target is at least this many units from where their handles
    #: put them (0: round every covered sample).
    elastic_candidate_gap: float = 1.0
    #: ``"both"``: fit each handle to the matches of both directions at once; ``"coverage"``:
    #: the thesis's choice of one direction, the one whose labelling covers more of the other
    #: frame (kept for comparison; chapter 5 shows it picking the wrong one).
    refit_mode: str = "both"
    #: Algorithm 4 cross-frame neighbours only for pairs matched in both directions (the
    #: thesis's chapter 6 suggestion) instead of every one-way match.
    mutual_pairs_only: bool = True
    #: Give every curve the majority handle of its samples (handles are clusters of whole
    #: curves) in the first ``iterations``; ``sample_label_iterations`` more follow with labels
    #: below the curve. Off: a handle is a set of samples from the first iteration on, as in
    #: the thesis (docs/solver.md, "Labels below the curve", has the measured trade-off).
    curve_level_clusters: bool = True
    #: With whole-curve clusters: this many MORE iterations after ``iterations`` with labels
    #: below the curve, starting from the whole-curve handles (the hybrid: cut-out parts settle
    #: as whole curves first, then a curve may split where per-sample data clearly asks for
    #: it). 0: whole curves throughout (the default until session 13; docs/solver.md).
    sample_label_iterations: int = 2
    #: ... in which every label but a sample's own costs this much more (data units per
    #: sample): a sample changes handle, and a curve splits, only where that fits clearly better.
    sample_label_margin: float = 3.0
    #: ... except samples their own label fits worse than this (data units): free to move.
    #: Samples of a mirrored handle keep it (``data_cost_cap`` more for any other label).
    sample_label_free_cost: float = 2.0
    #: ... and only samples with elastic targets (long bending strokes, branches) may leave
    #: their whole-curve handle; the others pay ``data_cost_cap`` to, as mirrored ones do.
    sample_label_targeted_only: bool = True
    #: Seed of every random choice: the same seed gives the same rig.
    seed: int = 0
    #: Draw the ``score_points`` samples that rank the candidates and the ``random_labels``
    #: put back each iteration at random with ``seed`` (thesis 4.8). Off (the default): an
    #: evenly spread choice, the same for every seed, so the rig does not depend on the seed
    #: (with random draws, seeds 0-7 of the bundled person gave 10-12 handles and control
    #: points up to 39 % of the diagonal apart; docs/solver.md, "Seeds").
    random_choices: bool = False

    #: Also propose mirrored motions: a part the artist drew flipped between the keys (Kenney's
    #: arms) then matches its own place, not its mirror twin's; its handle flips half-way.
    mirror_candidates: bool = True
    #: ... only from pairs of samples on filled shapes: flipping a part is a cut-out practice
    #: (a layer scaled by -1), while line art's strokes fit the mirror image of a look-alike
    #: (a stick figure's arm on the other arm: a handle that turns over in every in-between).
    mirror_filled_only: bool = True
    #: Data cost (units per sample) added to every mirrored candidate: ties go to rigid motions.
    mirror_penalty: float = 0.5
    #: A mirrored handle is kept only if its cluster's data cost beats the best rotation fitted
    #: to the same cluster by more than this (units per sample, mirror penalty included); else
    #: the rotation wins (a shin drawn by rotations only must not flip over half-way).
    mirror_margin: float = 0.0
    #: ... and only by a rotation that lands the cluster's centre within this many RMS radii of
    #: the cluster of where the mirror lands it (not on a mirror twin's place: Kenney's arms).
    mirror_same_place: float = 0.5
    #: Also offer each handle turned half a circle about its cluster (symmetric limbs fit both
    #: ways; the joint repair picks the one that keeps the joints closed).
    flip_alternatives: bool = True
    #: Joint-keeping alternatives per child handle each iteration: its parent's motion turned
    #: about their joint, at this many angles over the full circle (0: off).
    joint_angles: int = 36
    #: ... at most this many in all (fewer angles per handle when there are many handles).
    joint_budget: int = 720
    #: A root handle that fits turned half a circle within this many data units per sample of
    #: its own fit, and turns less that way, takes the half-turn (no spinning torso).
    root_flip_tolerance: float = 3.0
    #: A child handle that fits turned half a circle within this many data units per sample of
    #: its own fit, and turns less that way relative to its parent, takes the half-turn (a
    #: capsule limb matched end for end), if it keeps the joint (``child_flip_joint``);
    #: negative: off.
    child_flip_tolerance: float = 3.0
    #: ... and one that fits another handle's transform (its parent's, a neighbour's) within
    #: this many data units per sample, turning less that way, moves with it (a face detail
    #: that does not move gets no turn of its own; negative: off).
    child_merge_tolerance: float = 1.0
    #: An element (path, circle …) whose samples all belong to one handle moves with that
    #: handle alone (one-hot control weights): a part rigid in both keys stays rigid in every
    #: in-between (endpoints shared with another element keep their shared weights).
    rigid_elements: bool = True
    #: ... provided its handle alone lands it within this fraction of the diagonal as close to
    #: the deformed key as the blend does (a part rigid in both keys; where the blend fits a
    #: bending stroke better, the blend stays).
    rigid_element_slack: float = 0.002
    #: Warn when some element of the rig's t = 1 frame lies farther than this fraction of the
    #: diagonal from the deformed key (blended handles distort it; 0: never warn).
    distortion_warning: float = 0.03
    #: Samples of two clusters closer than this (units) touch: the handle tree's joints.
    joint_radius: float = 2.0
    #: ... or this many median sample spacings, if more (sparse samples on long curves).
    joint_spacing: float = 0.75
    #: Find the handle tree (children pivot at their joints and are interpolated relative to
    #: their parents); off: every handle is a root pivoting at its centroid (DESIGN step 13).
    handle_tree: bool = True
    #: How the tree picks its root (the handle the others swing from; it alone moves in a
    #: straight line between the keys): ``"motion"`` the handle that moves its samples least
    #: per neighbour (their mean distance between the keys over the number of handles it
    #: touches: a torso touching head, arms and legs, a chain's hip rather than its foot);
    #: ``"contacts-motion"`` the one touching the most others, of those the one moving least;
    #: ``"contacts"`` the one touching the most others, then the most contact, then the
    #: biggest (session 12's rule).
    tree_root: str = "motion"
    #: A child turning less than this (radians) relative to its parent pivots at the centre of
    #: their contact; beyond it, at the contact point their relative motion moves least.
    joint_min_turn: float = 0.1
    #: Contacts between two handles count exp(-|relative rotation| / this) when building the
    #: tree (radians; 0: contacts alone), so a handle hangs from the one it moves with.
    tree_angle_scale: float = 1.0
    #: ... and exp(-gap / (this * contact radius)), the gap being how far apart the two motions
    #: put their closest contact point: a joint holds in both keys (0: contacts alone).
    tree_gap_scale: float = 4.0
    #: Joint repair (core/solver/repair.py): labels within this data cost per sample of a
    #: cluster's best are its ambiguous alternatives; among them the one that keeps its joints
    #: closed and claims nobody else's match wins.
    repair_ambiguity: float = 2.0
    #: Labels per cluster weighed by the exact tree repair (dynamic programming over the tree of
    #: clusters, before the one-by-one repair; 0 turns it off).
    repair_tree_options: int = 24
    #: ... no two of which put the cluster's centre in the same cell this many units wide
    #: (and turn it into the same ``coarse_angle`` cell).
    repair_tree_spacing: float = 3.0
    #: Weight of the joint gap in the repair (per sample, at the cap).
    repair_joint_weight: float = 1.0
    #: Weight (per sample, at a half turn) of the repair's preference for smaller turns. Off:
    #: 0.1 lifts the synthetic cases 0.975 -> 0.983 but breaks the real zombie pair (ARI 0.74 ->
    #: 0.49), which turns a part more than its look-alike does.
    repair_turn_weight: float = 0.0
    #: Count ``mirror_penalty`` in the joint repair's data costs everywhere (issue 12's
    #: earlier default). False (the default): the repair leaves it out for a mirrored label
    #: of a cluster whose best rotation turns it end for end (``repair_mirror_turn``) and that
    #: has no rotation in its own place (``repair_mirror_place``): the penalty is a tie-break
    #: between a mirror and a rotation in one place, not against a look-alike's place. That
    #: mends Kenney's zombie idle -> walk, whose arms otherwise take their look-alikes' places
    #: turned 160 degrees (within 2 % 0.703 -> 0.997, seeds 0-3), held out unchanged; leaving
    #: the penalty out everywhere (both below negative) lost held out (lottie_motion 0.962 ->
    #: 0.938, wrong 0.2 -> 0.4; soft.py skin 0.731 -> 0.708; turns.py #100 0.991 -> 0.879).
    repair_mirror_penalty: bool = False
    #: With ``repair_mirror_penalty`` off, the penalty still counts for a mirrored label with a
    #: rigid rival in its place: a rotation within ``repair_ambiguity``, fitting no worse than
    #: the mirror with its penalty, that lands the cluster's centre within this many of its RMS
    #: radii of where the mirror does (as ``mirror_same_place``; the zombie mends for 0.25-2).
    #: Negative: no rivals. Alone (turn negative) it lost soft.py's tuning person_ref#2 (0.833
    #: -> 0.453).
    repair_mirror_place: float = 0.5
    #: ... and it counts for every label of a cluster whose best-fitting rotation turns it by
    #: at most this (radians; pi/2: less than end for end, as turns.py's ``wrong``): a small
    #: turn explains the part, a mirror need not. Negative: any turn. Alone (place negative)
    #: soft.py tuning 0.645 -> 0.641.
    repair_mirror_turn: float = 1.5707963267948966
    #: Contact points per pair of touching clusters kept to measure their joint.
    repair_contact_points: int = 24
    #: Weight (per sample) of the share of a cluster's matches already claimed by another.
    repair_overlap_weight: float = 5.0
    #: A cluster claims the other frame's samples within this distance (units).
    repair_claim_radius: float = 2.0
    #: Most clusters re-labelled by the repair per iteration (0 turns it off).
    repair_sweeps: int = 20
    #: A turning handle never hangs from a mirrored parent in the final handle tree: it becomes
    #: a root turning about its joint (``joints.free_from_mirrors``), so a wrongly mirrored
    #: body cannot swing a correctly solved limb through its in-betweens (issue 12).
    free_from_mirrors: bool = True
    #: ``child_flip_tolerance`` and ``child_merge_tolerance`` take an option only if it keeps
    #: the child's joint with its parent at most this many contact radii more open than the
    #: current transform does (an arm that really turned 150° keeps its shoulder only the right
    #: way round; negative: no test).
    child_flip_joint: float = 1.0
    #: In the final handle tree two handles whose motions put every contact point farther apart
    #: than this many ``tree_gap_scale`` × contact radii are not joined (negative: always
    #: joined): a handle solved in a look-alike's place cannot be the parent that swings
    #: correctly solved neighbours through the in-betweens (issue 12).
    tree_open_joint: float = 2.0

    # --- corrections (core/solver/constraints.py, issue 13) -----------------------------------
    #: Data cost per unit a label misses a pin by (beyond ``pin_tolerance``), on the samples
    #: within ``pin_radius`` of the pin, capped at ``data_cost_cap`` units: a strong preference.
    pin_weight: float = 5.0
    #: Samples within this many units of a pinned point feel the pin (at least the nearest).
    pin_radius: float = 3.0
    #: A pin is satisfied when its part carries the reference point within this many units of
    #: the deformed point (2 units = 2 % of the drawing's diagonal).
    pin_tolerance: float = 2.0
    #: Transforms fitted to each pin with up to this many of its nearest pins join the pool.
    pin_neighbours: int = 2
    #: A re-solve of the same drawings and settings keeps the previous solve's samples, initial
    #: candidates and their data costs (core/solver/reuse.py) when those costs fit in this many
    #: megabytes (Kenney's 250 curves: 36); 0 keeps only the samples and candidates.
    reuse_megabytes: int = 1024
    #: *Next alternative* also offers up to this many other places for a handle (the other
    #: arm's): the initial candidates that fit the cluster best elsewhere (alternatives.py).
    alternative_places: int = 3
    #: ... each landing the cluster's centre this many cluster radii (RMS) from the solved
    #: place and from each other ...
    alternative_separation: float = 1.5
    #: ... with a mean data cost on the cluster below this share of ``data_cost_cap``.
    alternative_cost: float = 0.5
    #: A re-solve with other corrections (a pin, a merge...) in the app starts from the previous
    #: solve's handles and labels and runs only this many last iterations (core/solver/reuse.py:
    #: about a second on a 250-curve sprite). 0: every iteration from the initial pool, exactly
    #: as a solve from scratch (``toonrig rig --corrections`` always solves from scratch).
    resolve_iterations: int = 2
    #: Coarse to fine (issue 16, core/solver/coarse.py): a frame of more samples than this runs
    #: the iterations on an evenly spaced subset of each curve's samples (``coarse_budget`` in
    #: all), then ``refine_iterations`` at full resolution from the coarse handles and labels.
    #: 0: every drawing at full resolution. Drawings at or below it solve exactly as without
    #: it. 5000: the old ``max_samples``, so every drawing solved at full resolution before is
    #: solved as before; above it (sampled more coarsely before) benchmarks/identity.py's
    #: 10,000-sample strokes go 90 -> 38 s CPU and within 2 % 0.089 -> 0.202, and boy.svg
    #: against itself (5,654 samples) takes 17 s. Not lower: at 5,000 samples it cost
    #: quality (strokes within 2 % 0.786 -> 0.410; Kenney's walk, forced coarse, 1.000 -> 0.913).
    coarse_samples: int = 5000
    #: ... about how many samples the subset keeps.
    coarse_budget: int = 2000
    #: ... every curve keeps at least this many of its samples in the subset.
    coarse_min_per_curve: int = 2
    #: ... iterations at full resolution after the coarse ones (at least 1).
    refine_iterations: int = 1
    #: ... labels of the initial pool their pool gets besides the coarse handles and their
    #: alternatives (``random_labels`` of a full iteration). 0: a refinement, not a new search
    #: (with 200, motions that fit symmetric parts of boy.svg at full resolution as well as the
    #: identity split its self-pair into 6 handles).
    refine_random_labels: int = 0

    # --- 12. weights (eq. 4.10) ---------------------------------------------------------------
    #: Smoothness of the weights over the neighbour graph; 0 gives the thesis's pure QP.
    weight_smoothness: float = 1.0
    #: At most this many handles influence a point (``None``: no cap): the QP's unknowns per
    #: sample (its own handle and the nearest fits) and each control point's weights.
    max_handles_per_point: int | None = 3
    #: Pull of each sample's weights towards its own handle (units² per sample for a full
    #: switch): where two handles fit a sample equally well at t = 1 the data term cannot
    #: choose, and a blend there bends a rigid part in every in-between (0: the thesis's QP).
    weight_label_prior: float = 0.0
    #: Weights below this are set to 0 and the rest renormalised (the QP solver leaves ~1e-8 dust).
    weight_floor: float = 1e-6
    #: A handle can weigh on a sample only if it maps the sample within this many units of its
    #: match (or is the sample's own label); keeps the QP small. ``None``: every handle.
    weight_support: float | None = 10.0

    # --- limits (refused with a clear message before memory runs out) -------------------------
    #: Largest SVG file read (bytes).
    max_file_bytes: int = 50_000_000
    #: Most curves in one drawing.
    max_curves: int = 5000
    #: Samples per frame the solver accepts (issue 16). With coarse to fine
    #: (``coarse_samples``) benchmarks/scale.py's strokes take, on this 2-core machine, 10,000
    #: samples 46 s CPU / 0.75 GB peak RSS and 20,000 samples 199 s / 2.2 GB (2026-12-24);
    #: before it, 10,000 took 410 s / 1.75 GB.
    max_samples: int = 20_000
    #: A drawing over ``max_samples`` is sampled more coarsely, down to this many per curve,
    #: before it is refused.
    budget_min_samples_per_curve: int = 2
    #: Deepest element nesting in an SVG.
    max_nesting_depth: int = 200
    #: Elements an SVG walk may visit, <use> copies included (bounds <use> bombs).
    svg_max_visits: int = 200_000
    #: Coordinates (root user space) beyond +-this are refused as enormous: float64 keeps about
    #: 16 digits, and the solver squares distances (1e308 overflows). See docs/limits.md.
    max_coordinate: float = 1e15
    #: A drawing whose bounding-box diagonal is at most this times max(1, largest |coordinate|)
    #: is refused as degenerate (all its geometry at one point: nothing to match).
    min_extent: float = 1e-9
    #: Most ``<`` in an SVG (tags, comments...), counted before parsing: millions of empty
    #: elements are refused at once instead of after a long parse (core/svg/degenerate.py).
    svg_max_tags: int = 1_000_000
    #: Most curves lying on top of one another (copies of one curve, reversed ones included);
    #: a higher stack makes neighbour graphs and shape contexts grow with its square.
    max_coincident_curves: int = 8
    #: Curves coincide when their control points agree within this fraction of the drawing's
    #: bounding-box diagonal (1 px on a 1000 px drawing; the real drawings of ../shared/data
    #: stack at most 5 curves so).
    coincident_tolerance: float = 1e-3
    #: Most pairs (sample, nearby curve point) counted by the shape contexts of one frame; a
    #: denser drawing counts every k-th curve point (the histograms are shares, so barely
    #: change). Bounds that stage's time and memory whatever the geometry.
    context_pair_budget: int = 10_000_000
    #: Most other curve ends one curve end is joined to in the neighbour graph (its nearest):
    #: a thousand strokes meeting at one point would otherwise give a million edges.
    max_touching_ends: int = 16
    #: Most in-between frames one ``toonrig export`` (or the app's export) writes; raise it
    #: with ``--max-inbetweens`` (each SVG frame is about the size of the drawing).
    max_inbetweens: int = 1000

    # --- many keys (core/solver/keys.py, core/solver/combine.py; issue 14) ------------------
    #: A key is unrelated to the reference when its pairwise rig puts fewer than this share of
    #: the reference samples within ``key_fit_distance`` of its curves, or covers less than
    #: this share of its samples (refused among three or more keys, a warning for a pair).
    key_min_fit: float = 0.7
    #: A plain pair is never refused; it is warned about when its fit share is below this
    #: (lower than ``key_min_fit``: a quick one-iteration rig of a real pair fits about half).
    pair_min_fit: float = 0.3
    #: Distance (units) within which a moved reference sample counts as on a key's curves.
    key_fit_distance: float = 3.0
    #: Fragments of the intersected labellings smaller than this many samples join the
    #: touching handle that fits them best.
    key_min_fragment: int = 3
    #: Two touching fragments become one handle while one rigid motion per key fitted to both
    #: moves each within this much (RMS, units) of its own best fit, in every key.
    key_merge_tolerance: float = 0.5

    def replace(self, **changes: Any) -> Config:
        """Return a copy with some fields changed (validated)."""
        return replace(self, **changes)

    @property
    def fine_iterations(self) -> int:
        """The iterations with labels below the curve that follow the whole-curve ones (the
        hybrid's ``sample_label_iterations``; 0 without whole-curve clusters)."""
        return self.sample_label_iterations if self.curve_level_clusters else 0

    @property
    def context_cap(self) -> float:
        """``descriptor_cap`` as the bound the data costs apply (``inf``: no cap)."""
        return self.descriptor_cap if self.descriptor_cap > 0.0 else float("inf")

    def to_dict(self) -> dict[str, Any]:
        """All fields as a JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """Build from a dict, ignoring unknown keys (forward compatible rig files)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})

    def __post_init__(self) -> None:
        problems = []
        if self.samples_per_curve < 1:
            problems.append("samples_per_curve must be at least 1")
        if self.min_samples_per_curve < 1:
            problems.append("min_samples_per_curve must be at least 1")
        if self.iterations < 1:
            problems.append("iterations must be at least 1")
        if not 0 <= self.sample_label_iterations <= 100:
            problems.append("sample_label_iterations must be between 0 and 100")
        for name in ("smooth_weight", "reliable_weight", "unreliable_weight", "label_cost",
                     "weight_smoothness", "data_cost_cap", "tangent_weight", "pin_weight",
                     "pin_radius", "pin_tolerance", "weight_label_prior",
                     "along_weight", "sample_label_margin", "sample_label_free_cost",
                     "elastic_weight", "elastic_cap", "elastic_window", "elastic_step_penalty",
                     "elastic_min_share", "elastic_start_window", "elastic_prior",
                     "elastic_min_length", "elastic_min_bend", "elastic_min_branch_length",
                     "elastic_candidate_gap", "gap_weight", "descriptor_cap"):
            value = getattr(self, name)
            if not (value >= 0.0) or value != value or value == float("inf"):
                problems.append(f"{name} must be a finite number >= 0")
        if not 0.01 <= self.elastic_spacing < float("inf"):
            problems.append("elastic_spacing must be a finite number >= 0.01")
        if self.elastic_cells < 0 or self.elastic_candidate_stride < 0:
            problems.append("elastic_cells and elastic_candidate_stride must be >= 0")
        if self.pin_neighbours < 0:
            problems.append("pin_neighbours must be >= 0")
        if self.max_candidates < 1:
            problems.append("max_candidates must be at least 1")
        if self.refit_mode not in ("both", "coverage"):
            problems.append("refit_mode must be 'both' or 'coverage'")
        if self.elastic_filled_branches not in ("forward", "both", "off"):
            problems.append("elastic_filled_branches must be 'forward', 'both' or 'off'")
        if self.tree_root not in ("contacts-motion", "contacts", "motion"):
            problems.append("tree_root must be 'contacts-motion', 'contacts' or 'motion'")
        if self.graphcut_backend not in ("auto", "gco", "maxflow"):
            problems.append("graphcut_backend must be 'auto', 'gco' or 'maxflow'")
        if self.gco_max_cycles < 1:
            problems.append("gco_max_cycles must be at least 1")
        if self.cut_shortlist < 0:
            problems.append("cut_shortlist must be at least 0")
        if self.parallel_min_entries < 0:
            problems.append("parallel_min_entries must be at least 0")
        if self.parallel_min_seconds < 0:
            problems.append("parallel_min_seconds must be at least 0")
        if self.cost_threads < 1:
            problems.append("cost_threads must be at least 1")
        if self.resolve_iterations < 0:
            problems.append("resolve_iterations must be at least 0")
        if self.coarse_samples < 0:
            problems.append("coarse_samples must be at least 0")
        if self.coarse_budget < 1:
            problems.append("coarse_budget must be at least 1")
        if self.refine_random_labels < 0:
            problems.append("refine_random_labels must be at least 0")
        if self.coarse_min_per_curve < 1:
            problems.append("coarse_min_per_curve must be at least 1")
        if not 1 <= self.refine_iterations <= 100:
            problems.append("refine_iterations must be between 1 and 100")
        if not 1 <= self.animation_digits <= 17:
            problems.append("animation_digits must be between 1 and 17")
        for name in ("animation_rigid_tolerance", "animation_key_tolerance"):
            if not 0.0 <= getattr(self, name) < 1.0:
                problems.append(f"{name} must be in [0, 1)")
        if self.max_handles_per_point is not None and self.max_handles_per_point < 1:
            problems.append("max_handles_per_point must be at least 1")
        if not 1 <= self.export_max_pieces <= 64:
            problems.append("export_max_pieces must be between 1 and 64")
        if not 0.0 < self.export_bend_tolerance < 1.0:
            problems.append("export_bend_tolerance must be in (0, 1)")
        if not 1 <= self.overlap_owners <= 8:
            problems.append("overlap_owners must be between 1 and 8")
        if not 2 <= self.overlap_neighbours <= 256:
            problems.append("overlap_neighbours must be between 2 and 256")
        if not 2 <= self.motion_frames <= 1000:
            problems.append("motion_frames must be between 2 and 1000")
        for name in ("svg_max_tags", "max_coincident_curves", "context_pair_budget",
                     "max_touching_ends", "kernel_chunk_entries"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be at least 1")
        for name in ("key_min_fit", "pair_min_fit"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                problems.append(f"{name} must be in [0, 1]")
        for name in ("key_fit_distance", "key_merge_tolerance"):
            value = getattr(self, name)
            if not (value >= 0.0) or value == float("inf"):
                problems.append(f"{name} must be a finite number >= 0")
        named = {p.split()[0] for p in problems}
        for problem in self._range_problems():  # one message per setting
            if problem.split()[0] not in named:
                named.add(problem.split()[0])
                problems.append(problem)
        if problems:
            raise ValueError("; ".join(problems))

    def _range_problems(self) -> list[str]:
        """Every number finite; sizes, counts and scales positive and bounded (settings come
        from ``--set`` and from untrusted rig files: a zero ring count or a NaN radius would
        otherwise fail deep inside a stage, and a NaN would silently turn a check off)."""
        problems = []
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                problems.append(f"{f.name} must be a finite number")
        for name, lo, hi in (("descriptor_rings", 1, 64), ("descriptor_sectors", 1, 64),
                             ("score_points", 1, 1_000_000), ("local_support", 1, 10_000),
                             ("repair_contact_points", 1, 10_000),
                             ("arclength_resolution", 2, 65_536), ("distance_grid", 2, 4096),
                             ("max_local_candidates", 1, 10_000_000),
                             ("gap_candidates", 1, 100_000), ("gap_cycles", 1, 100),
                             ("seed", 0, 2**63 - 1)):
            if not lo <= getattr(self, name) <= hi:
                problems.append(f"{name} must be between {lo} and {hi}")
        for name, top in (("descriptor_radius", 1e6), ("descriptor_spacing", 1e6),
                          ("scale_size", 1e6), ("svg_arc_max_degrees", 360.0),
                          ("max_coordinate", 1e300), ("gap_cap", 1e9)):
            if not 0.0 < getattr(self, name) <= top:
                problems.append(f"{name} must be above 0 and at most {top:g}")
        for name in ("smooth_weight", "reliable_weight", "unreliable_weight", "along_weight",
                     "label_cost", "data_cost_cap", "gap_weight"):  # energies stay in range
            if getattr(self, name) > 1e9:
                problems.append(f"{name} must be at most 1e9")
        for name in ("min_extent", "svg_singular_tolerance"):
            if getattr(self, name) < 0.0:
                problems.append(f"{name} must be at least 0")
        return problems


DEFAULT_CONFIG = Config()


def parse_setting(item: str) -> dict[str, Any]:
    """``"NAME=VALUE"`` for a :class:`Config` field, the value typed like the field's default.

    ``-`` in NAME counts as ``_``; booleans take 1/0, true/false, yes/no; an optional integer
    (default ``None``) also takes ``none``.

    Raises
    ------
    ValueError
        One line naming the problem: not NAME=VALUE, no such parameter, or a bad value.
    """
    name, sep, text = item.partition("=")
    name = name.strip().replace("-", "_")
    names = {f.name for f in fields(Config)}
    if not sep:
        raise ValueError(f"{item!r}: expected NAME=VALUE with NAME a parameter")
    if name not in names:
        from .cli_messages import closest, did_you_mean

        near = closest(name, sorted(names))
        hint = did_you_mean(near) if near else \
            f" (the closest are {', '.join(closest(name, sorted(names), cutoff=0))})"
        raise ValueError(f"{item!r}: no parameter named {name!r}{hint}; every parameter is in "
                         "docs/parameters.md")
    default = getattr(DEFAULT_CONFIG, name)
    word = text.strip().lower()
    try:
        if isinstance(default, bool):
            if word not in ("1", "0", "true", "false", "yes", "no"):
                raise ValueError(text)
            return {name: word in ("1", "true", "yes")}
        if default is None:
            return {name: None if word in ("none", "") else int(text)}
        kind: Any = type(default)
        return {name: kind(text)}
    except ValueError:
        raise ValueError(f"{item!r}: bad value for {name}") from None
