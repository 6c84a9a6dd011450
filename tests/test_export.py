"""Exports: SVG frames are the reference document re-posed, clusters SVG, PNG/GIF via Qt."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from toonrig.core import export
from toonrig.core.config import Config
from toonrig.core.errors import OutputError
from toonrig.core.rig import build_rig
from toonrig.core.svg import read_svg

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    folder = tmp_path_factory.mktemp("keys")
    ref_path, _, _, _, res = rigkit.write_arm(folder, angle=np.pi / 2)
    ref_path.write_text(rigkit.svg_text(read_svg(ref_path).curves, fill="#f4c27a"))
    ref, de = read_svg(ref_path), read_svg(folder / "def.svg")
    return build_rig(ref, de, res, Config())


def test_svg_frames_are_the_reference_document_with_new_geometry(rig, tmp_path) -> None:
    calls = []
    written = export.export_svg_frames(rig, tmp_path / "out", 2, "ease-in-out",
                                       progress=lambda d, t: calls.append((d, t)))
    assert [p.name for p in written] == [f"frame_000{i}.svg" for i in range(4)]
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    from toonrig.core.subdivide import bend_cuts, frame_pieces

    cuts = bend_cuts(rig, "ease-in-out")
    assert cuts == {}, "a rig of whole curves is exported uncut (docs/svg.md)"
    for i, path in enumerate(written):
        frame = read_svg(path)
        t = i / 3
        posed = rig.frame(t, "ease-in-out")
        pieces = frame_pieces(rig, cuts, t, "ease-in-out") if i else {}
        expected = np.concatenate([pieces.get(c, posed[c][None]) for c in range(len(posed))])
        np.testing.assert_allclose(frame.curves, expected, atol=1e-4)
        # same elements, ids and styles as the reference
        assert [e.id for e in frame.elements] == [e.id for e in rig.reference.elements]
        assert frame.elements[0].style["fill"] == "#f4c27a"
    np.testing.assert_allclose(read_svg(written[0]).curves, rig.reference.curves, atol=1e-6)
    assert not list((tmp_path / "out").glob("*.tmp"))


def test_cancel_stops_and_failures_leave_no_partial_frame(rig, tmp_path, monkeypatch) -> None:
    calls = {"n": 0}

    def cancel() -> bool:
        calls["n"] += 1
        return calls["n"] > 2

    export.export_svg_frames(rig, tmp_path / "c", 5)
    before = {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()}
    done = export.export_svg_frames(rig, tmp_path / "c", 2, "ease-in", cancel=cancel)
    assert done == []  # cancelled after 2 frames: the folder keeps the whole old set
    assert {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()} == before
    assert export.export_svg_frames(rig, tmp_path / "gone", 2, cancel=lambda: True) == []
    assert not (tmp_path / "gone").exists()  # a folder it created is not left behind
    import toonrig.core.svg as svg

    real = svg.svg_bytes
    count = {"n": 0}

    def flaky(*args, **kwargs):
        count["n"] += 1
        if count["n"] == 3:
            raise OutputError("disk full")
        return real(*args, **kwargs)

    monkeypatch.setattr(svg, "svg_bytes", flaky)
    with pytest.raises(OutputError):
        export.export_svg_frames(rig, tmp_path / "f", 4)
    assert not (tmp_path / "f").exists()  # nothing half-written, no empty folder
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="is a file"):
        export.prepare_folder(tmp_path / "file")


def test_clusters_svg_colours_each_handle(rig, tmp_path) -> None:
    path = export.write_clusters_svg(rig, tmp_path / "clusters.svg")
    root = ET.fromstring(path.read_bytes())
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g")}
    colours = export.handle_colours(2)
    assert colours[0] != colours[1]
    for name, drawing in (("reference", rig.reference), ("deformed", rig.deformed)):
        curves = [p for p in groups[name].iter(f"{SVG}path") if p.get("d", "").count("C") == 1]
        assert len(curves) == drawing.n_curves
        # the upper arm (curves 0-3) is handle 0, the forearm handle 1
        assert [p.get("stroke") for p in curves] == [colours[0]] * 4 + [colours[1]] * 4
        assert len(list(groups[name].iter(f"{SVG}circle"))) == 40


def test_render_png_and_gif(rig, tmp_path) -> None:
    from PIL import Image

    from toonrig.app import render

    image = render.render_svg(export.clusters_svg(rig), 400)
    assert max(image.width(), image.height()) == 400
    pil = render.to_pil(image)
    pixels = np.asarray(pil).reshape(-1, 3).astype(int)
    assert tuple(pixels[0]) == (255, 255, 255)
    for colour in export.handle_colours(2):
        rgb = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
        assert (np.abs(pixels - rgb).sum(1) < 30).sum() > 50, colour
    pngs = render.export_png_frames(rig, tmp_path / "png", 1, size=120)
    assert [p.name for p in pngs] == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    first = Image.open(pngs[0])
    assert max(first.size) == 120
    gif = render.export_gif(rig, tmp_path / "a.gif", 3, size=80)
    with Image.open(gif) as anim:
        assert anim.n_frames == 5 and max(anim.size) == 80
    assert render.export_gif(rig, tmp_path / "b.gif", 3, cancel=lambda: True) is None
    assert not (tmp_path / "b.gif").exists()
    with pytest.raises(OutputError, match="cannot render"):
        render.render_svg(b"not svg at all")
    # a white drawing on a dark sheet (the comparison sheets' background)
    white = (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">'
             b'<rect x="4" y="4" width="2" height="2" fill="#ffffff"/></svg>')
    sheet = np.asarray(render.side_by_side([white, white], 20, "#404040"))
    assert sheet.shape == (20, 40, 3)
    assert tuple(sheet[0, 0]) == (64, 64, 64) and tuple(sheet[10, 10]) == (255, 255, 255)
    assert tuple(sheet[10, 30]) == (255, 255, 255)


def test_frames_are_widened_alike_to_hold_the_whole_motion(tmp_path) -> None:
    """An arm swinging out of a tight canvas: every frame gets the same, larger canvas."""
    import dataclasses

    folder = tmp_path / "keys"
    folder.mkdir()
    ref_path, _, _, _, res = rigkit.write_arm(folder, angle=np.pi / 2)
    ref, de = read_svg(ref_path), read_svg(folder / "def.svg")
    tight = build_rig(ref, de, res, Config())
    # canvases that just hold each key
    boxes = []
    for curves in (tight.frame(0.0), tight.frame(1.0)):
        lo, hi = curves.reshape(-1, 2).min(0), curves.reshape(-1, 2).max(0)
        boxes.append(np.r_[lo, hi - lo])
    tight = dataclasses.replace(
        tight, reference=dataclasses.replace(tight.reference, viewbox=boxes[0]),
        deformed=dataclasses.replace(tight.deformed, viewbox=boxes[1]))
    pad = export.motion_padding(tight)
    assert pad.max() > 0.0  # the arm swings outside both keys' boxes mid-way
    written = export.export_svg_frames(tight, tmp_path / "out", 5)
    sizes = set()
    for i, path in enumerate(written):
        box = np.array(ET.parse(path).getroot().get("viewBox").split(), float)
        sizes.add(tuple(np.round(box[2:] - boxes[0][2:] * (1 - i / 6) - boxes[1][2:] * i / 6,
                                 6)))
        points = read_svg(path).curves.reshape(-1, 2)
        assert np.all(points >= box[:2] - 1e-6) and np.all(points <= box[:2] + box[2:] + 1e-6)
    assert len(sizes) == 1  # the same widening for every frame


def test_a_motion_inside_the_canvas_keeps_the_keys_framing(rig) -> None:
    np.testing.assert_array_equal(export.motion_padding(rig), np.zeros(4))
    box = np.array(ET.fromstring(export.frame_svg(rig, 1.0)).get("viewBox").split(), float)
    np.testing.assert_allclose(box, rig.deformed.viewbox)
