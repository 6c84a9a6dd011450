"""Issue 20: nothing destroyed, nothing mixed, nothing unbounded; rig files are untrusted.

Outputs only replace regular files and never an input; export sets are swapped whole under a
lock; tampered rig files give one clean line per problem (never exit 70, never silently
accepted nonsense); degenerate geometry is refused early or bounded; ``-q`` is quiet.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from toonrig.core import cli, exportset
from toonrig.core.config import Config
from toonrig.core.errors import OutputError, RigFileError
from toonrig.core.rig import build_rig
from toonrig.core.rigfile import load_rig, save_rig
from toonrig.core.solver.distance import context_stride
from toonrig.core.solver.neighbors import shared_endpoints

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rel")
    _, _, ref, de, res = rigkit.write_arm(folder)
    rig = build_rig(ref, de, res, Config(seed=3))
    return rig, save_rig(rig, folder / "arm.rig.json")


def _copy(made, folder: Path) -> Path:
    _, path = made
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("ref.svg", "def.svg", path.name):
        shutil.copy(path.parent / name, folder / name)
    return folder / path.name


# --- outputs ----------------------------------------------------------------------------------


def _specials(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "pipe.svg"
    os.mkfifo(fifo)
    sock_path = tmp_path / "sock.svg"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    sock.close()
    link = tmp_path / "link.svg"
    link.symlink_to(tmp_path / "elsewhere.svg")
    return {"a device": Path("/dev/null"), "a FIFO": fifo, "a socket": sock_path,
            "a symbolic link": link}


def test_pose_never_replaces_a_device_fifo_socket_or_link(made, tmp_path, capsys) -> None:
    rig_file = _copy(made, tmp_path / "r")
    ref, de = rig_file.parent / "ref.svg", rig_file.parent / "def.svg"
    for what, path in _specials(tmp_path).items():
        before = os.lstat(path)
        command = (["rig", ref, de, "-o", path] if what == "a device"  # pose wants *.svg
                   else ["pose", rig_file, "--t", "0.5", "-o", path])
        code, _, err = run(command, capsys)
        assert code == 1, what
        assert err.count("\n") == 1 and str(path) in err, err
        assert ("symbolic link" if "link" in what else "not a regular file") in err
        after = os.lstat(path)
        assert (after.st_mode, after.st_ino) == (before.st_mode, before.st_ino), what
    assert not (tmp_path / "elsewhere.svg").exists()  # not written through the link either
    assert Path("/dev/null").is_char_device()


def test_an_output_that_is_an_input_is_refused(made, tmp_path, capsys) -> None:
    rig_file = _copy(made, tmp_path)
    ref, de, rig_bytes = (tmp_path / "ref.svg").read_bytes(), (tmp_path / "def.svg").read_bytes(), \
        rig_file.read_bytes()
    os.link(tmp_path / "def.svg", tmp_path / "hardlink.svg")
    os.link(rig_file, tmp_path / "rig_alias.svg")  # the rig file under an .svg name
    cases = [
        (["rig", tmp_path / "ref.svg", tmp_path / "def.svg", "-o", tmp_path / "ref.svg"],
         "ref.svg"),
        (["rig", tmp_path / "ref.svg", tmp_path / "def.svg", "-o", tmp_path / "hardlink.svg"],
         "def.svg"),
        (["pose", rig_file, "--t", "0.5", "-o", tmp_path / "def.svg"], "def.svg"),
        (["pose", rig_file, "--t", "0.5", "-o", tmp_path / "rig_alias.svg"], rig_file.name),
        (["pose", rig_file, "--t", "0.5", "-o", tmp_path / "sub" / ".." / "ref.svg"], "ref.svg"),
    ]
    (tmp_path / "sub").mkdir()
    for argv, which in cases:
        code, _, err = run(argv, capsys)
        assert code == 1 and "is one of the inputs" in err and which in err, (argv, err)
    assert (tmp_path / "ref.svg").read_bytes() == ref
    assert (tmp_path / "def.svg").read_bytes() == de and rig_file.read_bytes() == rig_bytes
    rig, _ = made  # the app's save goes through the same check
    with pytest.raises(OutputError, match="is one of the inputs"):
        save_rig(rig, rig.reference.source)


# --- export sets --------------------------------------------------------------------------------


def _set(folder: Path, ext: str = "svg") -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob(f"frame_*.{ext}"))}


def test_a_failed_export_keeps_the_whole_old_set(made, tmp_path, monkeypatch, capsys) -> None:
    rig_file = _copy(made, tmp_path / "r")
    out = tmp_path / "frames"
    assert run(["export", rig_file, "-o", out, "--inbetweens", "10", "-q"], capsys)[0] == 0
    old = _set(out)
    assert len(old) == 12
    real = exportset.FrameSet.write

    def full_disk(self, name, data):
        if name == "frame_0003.svg":
            raise OutputError(f"{self.folder / name}: cannot write (No space left on device)")
        return real(self, name, data)

    monkeypatch.setattr(exportset.FrameSet, "write", full_disk)
    code, _, err = run(["export", rig_file, "-o", out, "--inbetweens", "4", "--easing",
                        "ease-in", "-q"], capsys)
    assert code == 1 and "No space left" in err
    assert _set(out) == old  # all 12 old frames, none overwritten, no leftovers
    assert sorted(p.name for p in out.iterdir()) == sorted(old)
    monkeypatch.setattr(exportset.FrameSet, "write", real)
    assert run(["export", rig_file, "-o", out, "--inbetweens", "4", "--easing", "ease-in",
                "-q"], capsys)[0] == 0
    new = _set(out)
    assert sorted(new) == [f"frame_{i:04d}.svg" for i in range(6)]
    assert new["frame_0002.svg"] != old["frame_0002.svg"]  # the new set, whole
    # a failed export into a new folder leaves no folder behind
    monkeypatch.setattr(exportset.FrameSet, "write", full_disk)
    assert run(["export", rig_file, "-o", tmp_path / "a" / "b", "--inbetweens", "4"],
               capsys)[0] == 1
    assert not (tmp_path / "a").exists()


def test_a_second_export_into_a_busy_folder_is_refused(made, tmp_path, capsys) -> None:
    rig_file = _copy(made, tmp_path / "r")
    out = tmp_path / "frames"
    assert run(["export", rig_file, "-o", out, "--inbetweens", "6", "-q"], capsys)[0] == 0
    old = _set(out)
    fd = os.open(out / exportset.LOCK_NAME, os.O_RDWR | os.O_CREAT)
    try:  # another process's export holds the folder (flock is per open file)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code, _, err = run(["export", rig_file, "-o", out, "--inbetweens", "1", "-q"], capsys)
        assert code == 1 and "another toonrig export is writing into this folder" in err
        assert _set(out) == old
    finally:
        os.close(fd)
    assert run(["export", rig_file, "-o", out, "--inbetweens", "1", "-q"], capsys)[0] == 0
    assert len(_set(out)) == 3 and not (out / exportset.LOCK_NAME).exists()


def test_an_export_refused_from_a_folder_it_created_leaves_the_holders_files(
        tmp_path, monkeypatch) -> None:
    # two exports into a new folder: this one creates it, the other locks it first and
    # stages its frames; the refused one must not clear the folder it "created"
    out = tmp_path / "new" / "frames"
    made_folders = exportset._make_folders
    held = []

    def created_then_taken(folder):
        created = made_folders(folder)
        fd = os.open(folder / exportset.LOCK_NAME, os.O_RDWR | os.O_CREAT)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        (folder / ".toonrig-stage-other").mkdir()
        (folder / ".toonrig-stage-other" / "frame_0000.svg").write_text("<svg/>")
        held.append(fd)
        return created

    monkeypatch.setattr(exportset, "_make_folders", created_then_taken)
    try:
        with (pytest.raises(OutputError, match="another toonrig export"),
              exportset.export_folder(out)):
            pass
        assert (out / exportset.LOCK_NAME).exists()
        assert (out / ".toonrig-stage-other" / "frame_0000.svg").read_text() == "<svg/>"
    finally:
        for fd in held:
            os.close(fd)


def test_a_failed_export_into_a_new_folder_removes_it_and_what_it_wrote(tmp_path) -> None:
    out = tmp_path / "new" / "frames"
    with pytest.raises(RuntimeError), exportset.export_folder(out) as folder:
        (folder / "frame_0000.svg").write_text("<svg/>")
        raise RuntimeError("cancelled")
    assert not (tmp_path / "new").exists()


def test_two_real_processes_never_mix_their_sets(made, tmp_path) -> None:
    rig_file = _copy(made, tmp_path / "r")
    out = tmp_path / "frames"
    exe = [sys.executable, "-m", "toonrig.core.cli", "export", str(rig_file), "-o", str(out),
           "-q", "--inbetweens"]
    jobs = [subprocess.Popen(exe + [k], stderr=subprocess.PIPE, text=True)
            for k in ("30", "3")]
    results = [(job.wait(timeout=600), job.stderr.read()) for job in jobs]
    assert any(code == 0 for code, _ in results), results
    for code, err in results:
        assert code == 0 or "another toonrig export" in err, err
    count = len(_set(out))
    assert count in (32, 5)  # one whole set, never a mixture
    assert not [p for p in out.iterdir() if p.name.startswith(".toonrig")]


def test_a_kill_during_the_switch_is_completed_by_the_next_export(made, tmp_path) -> None:
    rig, _ = made
    out = tmp_path / "frames"
    from toonrig.core.export import export_svg_frames

    export_svg_frames(rig, out, 6)
    # As if killed half-way through a switch to a 2-in-between set: old frames partly moved.
    stage = out / (exportset.STAGE_PREFIX + "x")
    stage.mkdir()
    for i in range(4):
        (stage / f"frame_{i:04d}.svg").write_bytes(b"new")
    (stage / exportset.COMPLETE_MARK).touch()
    (out / exportset.OLD_NAME).mkdir()
    for i in (5, 6, 7):
        os.rename(out / f"frame_{i:04d}.svg", out / exportset.OLD_NAME / f"frame_{i:04d}.svg")
    exportset.recover(out)
    assert _set(out) == {f"frame_{i:04d}.svg": b"new" for i in range(4)}
    # killed while writing: the staging is dropped, the set stays
    (out / (exportset.STAGE_PREFIX + "y")).mkdir()
    (out / (exportset.STAGE_PREFIX + "y") / "frame_0000.svg").write_bytes(b"half")
    exportset.recover(out)
    assert _set(out) == {f"frame_{i:04d}.svg": b"new" for i in range(4)}
    assert sorted(p.name for p in out.iterdir()) == sorted(_set(out))


def test_an_export_never_removes_an_input(made, tmp_path, capsys) -> None:
    rig, _ = made
    folder = tmp_path / "f"
    folder.mkdir()
    for name in ("ref.svg", "def.svg"):
        shutil.copy(Path(rig.reference.source).parent / name, folder / name)
    os.rename(folder / "def.svg", folder / "frame_0009.svg")
    text = (Path(rig.reference.source).parent / "arm.rig.json").read_text()
    (folder / "arm.rig.json").write_text(text.replace('"def.svg"', '"frame_0009.svg"'))
    code, _, err = run(["export", folder / "arm.rig.json", "-o", folder, "--inbetweens", "2"],
                       capsys)
    assert code == 1 and "frame_0009.svg: is one of the inputs" in err
    assert (folder / "frame_0009.svg").exists() and not list(folder.glob("frame_000[0-3]*"))


# --- rig files are untrusted ------------------------------------------------------------------


def _tamper(made, tmp_path: Path, edit) -> Path:
    path = _copy(made, tmp_path)
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    return path


def _matrix(value):
    return lambda d: d["handles"][0].__setitem__("matrix", value)


TAMPERED = [
    ("motion_frames", lambda d: d["params"].__setitem__("motion_frames", 100_000_000),
     "params.motion_frames: should be at most 1000"),
    ("energies", lambda d: d.__setitem__("energies", ["abc"]), "energies[0]: should be a number"),
    ("no handles", lambda d: d.__setitem__("handles", []), "at least one handle"),
    ("nul in path", lambda d: d["reference"].__setitem__("path", "ref\x00.svg"),
     "reference.path"),
    ("1e308 matrix", _matrix([[1, 0, 1e308], [0, 1, 0]]), "handles[0].matrix[0][2]: should be at"),
    ("string int", lambda d: d["labels"].__setitem__(0, "1"), "labels[0]: should be an integer"),
    ("fractional int", lambda d: d["correspondence"].__setitem__(0, 1.5),
     "correspondence[0]: should be an integer"),
    ("bool int", lambda d: d["handles"][0].__setitem__("parent", True),
     "handles[0].parent: should be an integer"),
    ("string float", lambda d: d["samples"]["reference"]["t"].__setitem__(0, "0.5"),
     "samples.reference.t[0]: should be a number"),
    ("huge control weights", lambda d: d["control_weights"][0][0].__setitem__(0, 1e300),
     "control_weights[0][0][0]: should be at most 1"),
    ("zero control weights",
     lambda d: d.__setitem__("control_weights", [[[0.0] * len(d["handles"])] * 4
                                                 for _ in d["control_weights"]]),
     "each control point's weights must sum to 1"),
    ("control weights sum to 5",
     lambda d: d.__setitem__("control_weights", [[[1.0] * 5 + [0.0] * (len(d["handles"]) - 5)]
                                                 * 4 for _ in d["control_weights"]]),
     "control_weights"),
    ("zero weights", lambda d: d.__setitem__("weights", [[0.0] * len(r) for r in d["weights"]]),
     "weights: rows must sum to 1"),
    ("zero matrix", _matrix([[0, 0, 0], [0, 0, 0]]), "not a rotation or mirrored rotation"),
    ("shear matrix", _matrix([[1, 0.5, 0], [0, 1, 0]]), "not a rotation or mirrored rotation"),
    ("scale matrix", _matrix([[0.5, 0, 0], [0, 0.5, 0]]), "not a rotation or mirrored rotation"),
    ("pivot 1e308", lambda d: d["handles"][0].__setitem__("pivot", [1e308, 0]),
     "handles[0].pivot[0]: should be at most"),
    ("nan", lambda d: d["samples"]["reference"]["xy"][0].__setitem__(0, float("nan")),
     "samples.reference.xy[0][0]: should be a finite number"),
    ("t out of range", lambda d: d["samples"]["reference"]["t"].__setitem__(0, 2.0),
     "samples.reference.t[0]: should be at most 1"),
    ("bad sha", lambda d: d["reference"].__setitem__("sha256", "abc"), "reference.sha256"),
    ("cycle", lambda d: [h.__setitem__("parent", (k + 1) % len(d["handles"]))
                         for k, h in enumerate(d["handles"])], "does not form a tree"),
    ("pose shear", lambda d: d.__setitem__("pose", {"transforms": [[[1, 1, 0], [0, 1, 0]]]
                                                    * len(d["handles"])}),
     "pose.transforms[0]: not a rotation"),
    ("pose count", lambda d: d.__setitem__("pose", {"transforms": []}),
     "pose.transforms: 0 for"),
    ("params bool", lambda d: d["params"].__setitem__("handle_tree", "yes"),
     "params.handle_tree: should be true or false"),
    ("params reader limit", lambda d: d["params"].__setitem__("max_file_bytes", 10**18),
     "params.max_file_bytes: should be at most"),
    ("params refit mode", lambda d: d["params"].__setitem__("refit_mode", "x" * 100),
     "params.refit_mode"),
    ("params config rule", lambda d: d["params"].__setitem__("refit_mode", "sideways"),
     "refit_mode must be"),
    ("too many samples", lambda d: d["samples"]["reference"].__setitem__("t", [0.5] * 200_001),
     "should have at most 200000 items"),
]


@pytest.mark.parametrize("name, edit, fragment", TAMPERED, ids=[t[0] for t in TAMPERED])
def test_tampered_rig_files_give_one_clean_line_per_problem(made, tmp_path, capsys, name, edit,
                                                            fragment) -> None:
    path = _tamper(made, tmp_path, edit)
    code, _, err = run(["pose", path, "--t", "0.5", "-o", tmp_path / "p.svg"], capsys)
    assert code == 1, err  # never 0 (nonsense accepted) nor 70 (internal error)
    lines = err.splitlines()
    assert all(line.startswith("toonrig: error: ") and path.name in line for line in lines)
    assert fragment in err, err
    assert not (tmp_path / "p.svg").exists()


def test_several_problems_are_listed_one_per_line(made, tmp_path, capsys) -> None:
    def edit(d):
        d["energies"] = ["abc"]
        d["labels"][0] = "1"
        d["handles"][0]["pivot"] = [1e308, 0]

    path = _tamper(made, tmp_path, edit)
    code, _, err = run(["export", path, "-o", tmp_path / "o", "--inbetweens", "1"], capsys)
    assert code == 1 and len(err.splitlines()) == 3, err
    assert not (tmp_path / "o").exists()


def test_the_rig_and_its_svgs_are_read_only_if_regular_and_inside(made, tmp_path) -> None:
    """A FIFO rig or SVG does not block; /dev/zero, /etc/passwd and ../ are refused."""
    path = _copy(made, tmp_path / "r")
    fifo = tmp_path / "r" / "fifo.rig.json"
    os.mkfifo(fifo)
    script = ("from toonrig.core.rigfile import load_rig\nimport sys\n"
              "try:\n    load_rig(sys.argv[1])\nexcept Exception as e:\n    print(e)\n")
    done = subprocess.run([sys.executable, "-c", script, str(fifo)], capture_output=True,
                          text=True, timeout=120)  # generous: a block would hang for ever
    assert "not a regular file" in done.stdout
    data = json.loads(path.read_text())
    messages = {}
    os.mkfifo(tmp_path / "r" / "pipe.svg")
    for target in ("/dev/zero", "/etc/passwd", "../outside.svg", "pipe.svg", "nothing.svg",
                   "ref.svg"):
        data["deformed"]["path"] = target
        bad = tmp_path / "r" / "bad.rig.json"
        bad.write_text(json.dumps(data))
        with pytest.raises(RigFileError) as info:
            load_rig(bad)
        messages[target] = str(info.value).replace(target, "X")
    for target in ("/dev/zero", "/etc/passwd", "../outside.svg"):
        assert "outside the rig file's folder" in messages[target]
    assert "--allow-outside" in messages["/etc/passwd"]
    # missing, a FIFO, and present-but-different give one message: no oracle
    assert messages["pipe.svg"] == messages["nothing.svg"] == messages["ref.svg"]
    for target in ("/dev/zero", "/etc/passwd"):  # allowed outside: still only regular files
        data["deformed"]["path"] = target
        bad.write_text(json.dumps(data))
        with pytest.raises(RigFileError, match="missing, unreadable or not the file"):
            load_rig(bad, allow_outside=True)
    link = tmp_path / "r" / "link.svg"  # a link inside pointing outside is outside
    link.symlink_to("/etc/passwd")
    data["deformed"]["path"] = "link.svg"
    bad.write_text(json.dumps(data))
    with pytest.raises(RigFileError, match="outside the rig file's folder"):
        load_rig(bad)


# --- unbounded work -------------------------------------------------------------------------


def test_quiet_drops_the_solver_warning(tmp_path, capsys, monkeypatch) -> None:
    import toonrig.core.rig as rig_module

    real = rig_module.build_rig

    def warn_then_build(*args, **kwargs):
        warnings.warn("Solution may be inaccurate. Try another solver, adjusting the solver "
                      "settings, or solve with verbose=True for more information.",
                      UserWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(rig_module, "build_rig", warn_then_build)
    ref, de, *_ = rigkit.write_arm(tmp_path)
    code, _, err = run(["rig", ref, de, "-o", tmp_path / "q.rig.json", "-q", "--iterations",
                        "1"], capsys)
    assert code == 0 and err == ""
    code, _, err = run(["rig", ref, de, "-o", tmp_path / "v.rig.json", "--iterations", "1"],
                       capsys)
    assert code == 0
    lines = [line for line in err.splitlines() if "inaccurate" in line]
    assert lines == ["toonrig: warning: Solution may be inaccurate. Try another solver, "
                     "adjusting the solver settings, or solve with verbose=True for more "
                     "information."]


def test_shape_contexts_thin_piled_up_curves_to_the_budget() -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (500, 2))
    dense = np.repeat(rng.uniform(0, 10, (100, 2)), 1000, axis=0)  # 100 points x 1000 copies
    stride = context_stride(xy, dense, 20.0, 1_000_000)
    assert stride == 50  # 500 x 100,000 pairs / 1e6 (all within one radius)
    assert context_stride(xy, dense[:100], 20.0, 1_000_000) == 1  # ordinary: untouched


def test_thousand_curve_ends_at_one_point_stay_bounded() -> None:
    angles = np.linspace(0, 2 * np.pi, 1000, endpoint=False)
    tips = np.stack([np.cos(angles), np.sin(angles)], 1) * 40
    curves = np.stack([np.zeros_like(tips), tips / 3, 2 * tips / 3, tips], 1)
    touch = shared_endpoints(curves, 0.5, max_touching=16)
    assert 1000 // 2 <= len(touch) <= 2000 * 16  # not the 499,500 pairs of the centre
    # every curve still joins the star (connected through the capped pairs)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(touch)), (touch[:, 0], touch[:, 2])), shape=(1000, 1000))
    assert connected_components(graph, directed=False)[0] == 1
    from scipy.spatial import cKDTree

    few = curves[::100]  # 10 curves, the centre shared by all: below the cap every pair counts
    ends = np.concatenate([few[:, 0], few[:, 3]])
    expected = cKDTree(ends).query_pairs(0.5, output_type="ndarray")
    assert len(shared_endpoints(few, 0.5)) == len(expected) == 10 * 9 // 2


def _star(n: int, radius: float = 40.0) -> np.ndarray:
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    tips = np.stack([np.cos(angles), np.sin(angles)], 1) * radius
    return np.stack([np.zeros_like(tips), tips / 3, 2 * tips / 3, tips], 1)


def test_no_curve_end_joins_a_thousand_others() -> None:
    """The graph cut's cost at a star's centre: each end chose its 16 nearest, but all chose
    the same few, which then had ~1,000 neighbours; now no end is in more than 3 x 16 pairs,
    and the star stays one stroke."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from toonrig.core.sampling import sample_curves
    from toonrig.core.solver.neighbors import neighbor_edges, touching_pairs

    curves = _star(1000)
    touch = shared_endpoints(curves, 0.5, max_touching=16)
    ends = np.concatenate([touch[:, :2], touch[:, 2:]])
    per_end = np.unique(ends, axis=0, return_counts=True)[1]
    assert per_end.max() <= 3 * 16
    graph = coo_matrix((np.ones(len(touch)), (touch[:, 0], touch[:, 2])), shape=(1000, 1000))
    assert connected_components(graph, directed=False)[0] == 1
    samples = sample_curves(curves, Config(samples_per_curve=5, adaptive_samples=False))
    edges = neighbor_edges(samples, curves, 0.5)
    assert np.bincount(edges.ravel()).max() <= 3 * 16 + 2
    # two coincident piles far apart stay two pieces, each bounded
    piles = np.concatenate([np.zeros((500, 2)), np.full((500, 2), 10.0)])
    pairs = touching_pairs(piles, 0.5, 8)
    assert np.bincount(pairs.ravel()).max() <= 3 * 8
    assert not np.any((pairs[:, 0] < 500) & (pairs[:, 1] >= 500))


def test_ordinary_joints_keep_every_pair() -> None:
    """Below the crowding bound the pairs are exactly those within the tolerance (so ordinary
    drawings' neighbour graphs, and results, are unchanged)."""
    from scipy.spatial import cKDTree

    from toonrig.core.solver.neighbors import touching_pairs

    rng = np.random.default_rng(4)
    points = np.concatenate([rng.uniform(0, 100, (400, 2)),
                             np.repeat(rng.uniform(0, 100, (20, 2)), 12, axis=0)])  # 12-joints
    got = touching_pairs(points, 0.5, 16)
    expected = np.unique(np.sort(cKDTree(points).query_pairs(0.5, output_type="ndarray"),
                                 axis=1), axis=0)
    np.testing.assert_array_equal(got, expected)


def test_manifests_and_corrections_files_are_read_only_if_regular(tmp_path) -> None:
    """Relatives of the rig-file FIFO: the other untrusted inputs must not block either."""
    script = ("import sys\nfrom toonrig.core.batch.manifest import load_manifest\n"
              "from toonrig.core.corrections import load_corrections\n"
              "for load in (load_manifest, load_corrections):\n"
              "    try:\n        load(sys.argv[1])\n    except Exception as e:\n        print(e)\n")
    fifo = tmp_path / "jobs.csv"
    os.mkfifo(fifo)
    done = subprocess.run([sys.executable, "-c", script, str(fifo)], capture_output=True,
                          text=True, timeout=120)  # generous: a block would hang for ever
    assert done.stdout.count("not a regular file") == 2, done.stdout + done.stderr
    done = subprocess.run([sys.executable, "-c", script, "/dev/zero"], capture_output=True,
                          text=True, timeout=120)
    assert done.stdout.count("not a regular file") == 2, done.stdout + done.stderr
