"""``toonrig batch``: manifests, a process per job, resuming, the report, local and on Dask."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core import cli
from toonrig.core.batch.isolate import Limits, _crash, run_isolated
from toonrig.core.batch.job import job_to_dict
from toonrig.core.batch.manifest import ManifestError, load_manifest
from toonrig.core.batch.stamp import job_keys, stamp_path
from toonrig.core.rigfile import load_rig
from toonrig.core.svg import read_svg
from toonrig.resources import example_pairs

#: Few samples and one iteration: the batch machinery is under test here, not the solver.
FAST = "iterations=1;samples_per_curve=4"
#: Settings no machine solves in a second (person at 32 samples per curve, 40 iterations).
SLOW = "iterations=40;samples_per_curve=32;adaptive_samples=false"
HEADER = "reference,deformed,rig,export,inbetweens,format,set\n"


def make_scene(folder: Path, names=("simple", "arm", "fish", "person")) -> Path:
    """The bundled examples plus one bad file and one many-key row (with an unrelated key), in
    a manifest."""
    keys = folder / "keys"
    keys.mkdir(parents=True)
    for ref, de in example_pairs().values():
        shutil.copy(ref, keys / ref.name)
        shutil.copy(de, keys / de.name)
    (keys / "bad_ref.svg").write_text("this is not an SVG file\n")
    rows = [f"keys/{n}_ref.svg,keys/{n}_def.svg,out/{n}.rig.json,out/{n},1,svg,{FAST}"
            for n in names]
    rows.append(f"keys/bad_ref.svg,keys/arm_def.svg,out/bad.rig.json,out/bad,1,svg,{FAST}")
    rows.append("keys/arm_ref.svg,keys/arm_def.svg;keys/fish_def.svg,out/many.rig.json,,,,")
    manifest = folder / "scene.csv"
    manifest.write_text("# a scene's key pairs\n" + HEADER + "\n".join(rows) + "\n")
    (folder / "out").mkdir()
    return manifest


def batch(argv, capsys):
    code = cli.main(["batch", *map(str, argv)])
    return code, capsys.readouterr().err


def statuses(report: Path) -> dict[str, str]:
    data = json.loads(report.read_text())
    return {job["name"]: job["status"] for job in data["jobs"]}


def check_scene(folder: Path, report: Path, names) -> dict:
    """Every good job wrote a loadable rig, its frames and a stamp; the report says so."""
    data = json.loads(report.read_text())
    assert data["format"] == "toonrig.batch-report"
    jobs = {job["name"]: job for job in data["jobs"]}
    assert [j["name"] for j in data["jobs"]] == [*names, "bad", "many"]  # manifest order
    for name in names:
        job = jobs[name]
        assert job["status"] in ("done", "skipped"), job
        rig = load_rig(folder / "out" / f"{name}.rig.json", allow_outside=True)
        assert rig.config.iterations == 1 and rig.config.samples_per_curve == 4
        assert job["handles"] == rig.n_handles >= 1
        assert job["samples"] == [len(rig.result.ref_samples), len(rig.result.def_samples)]
        assert 0 <= job["fit_mean"] <= job["fit_max"] and 0 <= job["matched"] <= 100
        frames = sorted((folder / "out" / name).glob("frame_*.svg"))
        assert len(frames) == 3 and job["files"] == 3
        mid = read_svg(frames[1])
        np.testing.assert_allclose(mid.curves, rig.frame(0.5), atol=1e-3)
        assert stamp_path(folder / "out" / f"{name}.rig.json").is_file()
        assert job["command"].startswith("toonrig rig ")
        assert job["rig"] == str(folder / "out" / f"{name}.rig.json")
        assert job["export"] == str(folder / "out" / name)
    assert jobs["bad"]["status"] == "failed"
    assert "bad_ref.svg" in jobs["bad"]["error"] and "\n" not in jobs["bad"]["error"]
    assert not (folder / "out" / "bad.rig.json").exists()
    # a many-key row is one rig over all its keys; this one's second key (a fish, for an arm)
    # shares nothing plausible with the reference, and the job says so by name
    assert jobs["many"]["status"] == "failed"
    assert "fish_def.svg: key 2 shares nothing plausible" in jobs["many"]["error"]
    assert not list(folder.rglob("*.tmp"))
    return jobs


# --- manifests -------------------------------------------------------------------------------


def test_csv_manifest_rows_become_jobs_and_bad_rows_fail_alone(tmp_path) -> None:
    (tmp_path / "m.csv").write_text(
        "\ufeff# comment line\n"
        "Reference,deformed,rig,export,inbetweens,format,set,notes\n"
        "a.svg,b.svg,out/ab.rig.json,frames/ab,3,PNG,seed=4;label_cost=300,hello\n"
        "\n"
        "a.svg,b.svg;c.svg,out/many.rig.json,,,,,\n"
        "a.svg,b.svg,out/x.rig.json,frames/x,lots,svg,,\n"
        "a.svg,b.svg,out/y.rig.json,frames/y,,svg,,\n"
        "a.svg,b.svg,out/z.rig.json,,,,nosuch=3,\n"
        "a.svg,b.svg,out/w.rig.json,,,,iterations=0,\n"
        "a.svg,b.svg,out/v.rig.json,frames/v,2,jpeg,,\n")
    manifest = load_manifest(tmp_path / "m.csv")
    assert any("'notes' ignored" in w for w in manifest.warnings)
    good, many, lots, no_k, unknown, invalid, fmt = manifest.jobs
    assert good.error is None and good.name == "ab" and good.row == "m.csv:3"
    assert good.reference == tmp_path / "a.svg" and good.deformed == (tmp_path / "b.svg",)
    assert good.export == tmp_path / "frames/ab" and good.inbetweens == 3
    assert good.format == "png" and good.settings == ("seed=4", "label_cost=300")
    assert good.config().seed == 4 and good.config().label_cost == 300.0
    assert good.rig_argv()[-4:] == ["--set", "seed=4", "--set", "label_cost=300"]
    # many keys (issue 14): one rig over the reference and both keys
    assert many.error is None and many.row == "m.csv:5"
    assert many.deformed == (tmp_path / "b.svg", tmp_path / "c.svg")
    assert many.rig_argv()[:4] == ["rig", str(tmp_path / "a.svg"), str(tmp_path / "b.svg"),
                                   str(tmp_path / "c.svg")]
    assert "inbetweens must be a whole number" in lots.error
    assert "export needs inbetweens" in no_k.error
    assert "nosuch" in unknown.error and "iterations must be at least 1" in invalid.error
    assert "format 'jpeg'" in fmt.error


def test_whole_manifest_problems_are_one_line_errors(tmp_path, capsys) -> None:
    bad = {
        "nocol.csv": "reference,deformed\na.svg,b.svg\n",
        "empty.csv": "# nothing\n",
        "twice.csv": "reference,deformed,rig\na.svg,b.svg,o.rig.json\nc.svg,d.svg,o.rig.json\n",
        "self.csv": "reference,deformed,rig\na.svg,b.svg,a.svg\n",
        "bad.toml": "[[job]\n",
    }
    for name, text in bad.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ManifestError):
            load_manifest(tmp_path / name)
        code, err = batch([tmp_path / name], capsys)
        assert code == 1 and err.startswith("toonrig: error: ") and err.count("\n") == 1, err
    code, err = batch([tmp_path / "missing.csv"], capsys)
    assert code == 1 and "missing.csv" in err


def test_toml_manifest_with_defaults_and_a_csv(tmp_path) -> None:
    (tmp_path / "shots").mkdir()
    (tmp_path / "shots" / "pairs.csv").write_text(
        "reference,deformed,rig,set\nr.svg,d.svg,r.rig.json,seed=9\n")
    (tmp_path / "scene.toml").write_text(
        'csv = "shots/pairs.csv"\n'
        "[defaults]\n"
        "inbetweens = 2\nexport = \"\"\n"
        "set = { iterations = 2, adaptive_samples = false }\n"
        "[[job]]\n"
        'reference = "a.svg"\ndeformed = ["b.svg"]\nrig = "a.rig.json"\n'
        'export = "frames/a"\nformat = "gif"\nset = "seed=3"\n'
        "[[job]]\n"
        'reference = "a.svg"\ndeformed = ["b.svg", "c.svg"]\nrig = "m.rig.json"\n')
    from_csv, job, many = load_manifest(tmp_path / "scene.toml", {"set": ["label_cost=5"]}).jobs
    assert from_csv.reference == tmp_path / "shots" / "r.svg"
    assert from_csv.rig == tmp_path / "shots" / "r.rig.json"
    assert "inbetweens given but no export folder" in from_csv.error  # the default's K
    assert job.error is None and job.format == "gif" and job.inbetweens == 2
    config = job.config()
    assert (config.label_cost, config.iterations, config.adaptive_samples, config.seed) == \
        (5.0, 2, False, 3)
    assert many.deformed == (tmp_path / "b.svg", tmp_path / "c.svg")  # one rig over 3 keys
    assert "inbetweens given but no export folder" in many.error  # the default's K again


def test_keys_follow_inputs_settings_and_version(tmp_path) -> None:
    ref, de = example_pairs()["arm"]
    (tmp_path / "m.csv").write_text(HEADER + f"{ref},{de},a.rig.json,f,1,svg,seed=1\n"
                                    f"{ref},{de},b.rig.json,g,1,svg,seed=2\n"
                                    f"{ref},{de},c.rig.json,h,2,svg,seed=1\n")
    one, two, three = load_manifest(tmp_path / "m.csv").jobs
    k1, k2, k3 = (job_keys(j, "1.0") for j in (one, two, three))
    assert k1.rig != k2.rig and k1.rig == k3.rig and k1.export != k3.export
    assert job_keys(one, "1.1").rig != k1.rig and job_keys(one, "1.0") == k1
    assert stamp_path(tmp_path / "a.rig.json") == tmp_path / "a.batch.json"


def test_a_corrections_column_is_passed_on_and_part_of_the_key(tmp_path) -> None:
    from toonrig.core.batch.runner import plan

    ref, de = example_pairs()["arm"]
    fix = tmp_path / "fix.json"
    fix.write_text('{"version": 1}\n')
    (tmp_path / "m.csv").write_text("reference,deformed,rig,corrections\n"
                                    f"{ref},{de},a.rig.json,fix.json\n"
                                    f"{ref},{de},b.rig.json,nofix.json\n")
    manifest = load_manifest(tmp_path / "m.csv")
    job = manifest.jobs[0]
    assert job.corrections == fix and job.rig_argv()[-2:] == ["--corrections", str(fix)]
    before = job_keys(job)
    fix.write_text('{"version": 1, "together": [[0, 1]]}\n')
    assert job_keys(job).rig != before.rig
    first, second = plan(manifest)
    assert first.action == "run"
    assert second.action == "fail" and "nofix.json: no such file" in second.error


# --- one job in its own process --------------------------------------------------------------


def one_job(tmp_path: Path, settings: str, name: str = "person") -> dict:
    ref, de = example_pairs()[name]
    (tmp_path / "m.csv").write_text(HEADER + f"{ref},{de},out.rig.json,frames,1,svg,{settings}\n")
    job = load_manifest(tmp_path / "m.csv").jobs[0]
    keys = job_keys(job)
    return {"job": job_to_dict(job), "keys": {"rig": keys.rig, "export": keys.export},
            "solve": True}


def test_a_job_over_its_time_limit_is_killed_and_leaves_nothing(tmp_path) -> None:
    result = run_isolated(one_job(tmp_path, SLOW), Limits(time_limit=1.0))
    assert result["status"] == "timeout" and "time limit of 1 s" in result["error"]
    assert not (tmp_path / "out.rig.json").exists() and not (tmp_path / "out.batch.json").exists()
    assert not list(tmp_path.rglob("*.tmp"))


@pytest.mark.parametrize("fresh", [False, True], ids=["forked", "fresh-interpreter"])
def test_a_job_over_its_memory_limit_fails_alone(tmp_path, fresh) -> None:
    result = run_isolated(one_job(tmp_path, FAST, "arm"), Limits(memory_mb=1), fresh=fresh)
    assert result["status"] == "memory", result
    assert "memory" in result["error"] and not (tmp_path / "out.rig.json").exists()
    result = run_isolated(one_job(tmp_path, FAST, "arm"), Limits(memory_mb=0), fresh=fresh)
    assert result["status"] == "done" and result["handles"] >= 1


def test_a_dead_process_is_reported_with_its_last_words() -> None:
    crash = _crash(-11, "Fatal Python error: Segmentation fault\n", Limits(), 1.0)
    assert crash["status"] == "crashed" and "SIGSEGV" in crash["error"]
    assert "Segmentation fault" in crash["error"]
    died = _crash(1, "Traceback...\nImportError: no module named x\n", Limits(), 1.0)
    assert "(exit status 1): ImportError: no module named x" in died["error"]


# --- whole batches ---------------------------------------------------------------------------


def test_local_batch_runs_reports_and_resumes(tmp_path, capsys) -> None:
    names = ("simple", "arm", "fish", "person")
    manifest = make_scene(tmp_path, names)
    report = tmp_path / "scene.report.json"
    code, err = batch([manifest, "--jobs", "2"], capsys)
    assert code == 1  # the bad jobs fail, the others finish
    jobs = check_scene(tmp_path, report, names)
    assert all(jobs[n]["status"] == "done" and jobs[n]["rig_action"] == "solved" for n in names)
    assert "job     status" in err and "4 done" in err and "2 failed" in err
    assert "[6/6]" in err and "bad: failed" in err
    rig_bytes = (tmp_path / "out" / "arm.rig.json").read_bytes()

    # Nothing changed: every good job is skipped, the bad ones fail again.
    code, err = batch([manifest, "--jobs", "2"], capsys)
    assert code == 1
    jobs = check_scene(tmp_path, report, names)
    assert all(jobs[n]["status"] == "skipped" for n in names)
    assert jobs["arm"]["handles"] >= 1 and "4 skipped" in err
    assert (tmp_path / "out" / "arm.rig.json").read_bytes() == rig_bytes

    # One export setting changed: re-export from the same rig; one input changed: re-solve;
    # a rig removed: solved again.
    text = manifest.read_text()
    text = text.replace("out/arm,1,svg", "out/arm,0,svg")
    manifest.write_text(text)
    fish = tmp_path / "keys" / "fish_def.svg"
    fish.write_text(fish.read_text().replace("</svg>", "<!-- touched --></svg>"))
    (tmp_path / "out" / "simple.rig.json").unlink()
    code, err = batch([manifest, "--jobs", "2", "-q"], capsys)
    assert code == 1 and err == ""
    jobs = {j["name"]: j for j in json.loads(report.read_text())["jobs"]}
    assert (jobs["arm"]["status"], jobs["arm"]["rig_action"]) == ("done", "reused")
    assert (tmp_path / "out" / "arm.rig.json").read_bytes() == rig_bytes
    assert sorted(p.name for p in (tmp_path / "out" / "arm").iterdir()) == \
        ["frame_0000.svg", "frame_0001.svg"]  # the old middle frame went with the old count
    assert (jobs["fish"]["status"], jobs["fish"]["rig_action"]) == ("done", "solved")
    assert (jobs["simple"]["status"], jobs["simple"]["rig_action"]) == ("done", "solved")
    assert jobs["person"]["status"] == "skipped"

    # --force runs everything; --dry-run only says what would happen.
    code, err = batch([manifest, "--dry-run"], capsys)
    assert code == 0 and "person: skip (up to date)" in err and "bad: solve" in err
    code, err = batch([manifest, "--dry-run", "--force"], capsys)
    assert "person: solve and export" in err


def test_dask_batch_on_a_local_cluster(tmp_path, capsys) -> None:
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed")
    names = ("arm", "fish")
    manifest = make_scene(tmp_path, names)
    report = tmp_path / "dask.json"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        code, err = batch([manifest, "--scheduler", address, "--report", report], capsys)
        assert code == 1, err
        jobs = check_scene(tmp_path, report, names)
        assert all(jobs[n]["status"] == "done" for n in names)
        assert json.loads(report.read_text())["engine"] == f"dask scheduler {address}"
        code, err = batch([manifest, "--scheduler", address, "--report", report], capsys)
        assert code == 1
        jobs = check_scene(tmp_path, report, names)
        assert all(jobs[n]["status"] == "skipped" for n in names)
    code, err = batch([manifest, "--scheduler", "tcp://127.0.0.1:9", "--force"], capsys)
    assert code == 1 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err


def test_scheduler_without_dask_says_how_to_install_it(tmp_path, capsys, monkeypatch) -> None:
    manifest = tmp_path / "m.csv"
    manifest.write_text("reference,deformed,rig\na.svg,b.svg,c.rig.json\n")
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    code, err = batch([manifest, "--scheduler", "tcp://127.0.0.1:8786"], capsys)
    assert code == 1 and "pip install 'toonrig[dask]'" in err and err.count("\n") == 1
    code, err = batch([manifest, "--jobs", "0"], capsys)
    assert code == 2 and "--jobs must be at least 1" in err


def _terminal_sigint() -> None:
    """In the child before it runs: SIGINT as a terminal's foreground command has it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_ctrl_c_stops_cleanly_and_a_rerun_resumes(tmp_path) -> None:
    ref, de = example_pairs()["arm"]
    pref, pdef = example_pairs()["person"]
    manifest = tmp_path / "m.csv"
    manifest.write_text(HEADER + f"{ref},{de},quick.rig.json,quick,1,svg,{FAST}\n"
                        f"{pref},{pdef},slow1.rig.json,slow1,1,svg,{SLOW}\n"
                        f"{pref},{pdef},slow2.rig.json,slow2,1,svg,{SLOW}\n"
                        f"{pref},{pdef},slow3.rig.json,slow3,1,svg,{SLOW}\n")
    toonrig = Path(sys.executable).with_name("toonrig")
    # (--time-limit only bounds the test if something goes wrong: the slow jobs are stopped
    # by Ctrl-C long before it.)
    # Ctrl-C as in a terminal: SIGINT at its default and unblocked in the command, whatever
    # this test process passes on (a shell's background job without job control passes
    # SIG_IGN, and Python then never raises KeyboardInterrupt: in 2 of 4 full runs of a
    # fresh clone the batch finished as if no Ctrl-C had come)
    proc = subprocess.Popen([str(toonrig), "batch", str(manifest), "--jobs", "2",
                             "--time-limit", "600"],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            preexec_fn=_terminal_sigint)
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:  # the quick job finishes while the slow ones run
        seen.append(line)
        if "] quick: " in line:
            break
    assert "quick: done" in seen[-1], "".join(seen)
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=300)  # generous: CI shares 2 cores
    assert proc.returncode == 130, "".join(seen) + rest
    assert "interrupted; run the same command again to resume" in rest
    data = json.loads((tmp_path / "m.report.json").read_text())
    assert data["interrupted"] is True
    got = statuses(tmp_path / "m.report.json")
    assert got["quick"] == "done" and got["slow1"] == "cancelled"
    assert got["slow3"] == "not run"
    for name in ("slow1", "slow2", "slow3"):
        assert not (tmp_path / f"{name}.rig.json").exists()
        assert not (tmp_path / f"{name}.batch.json").exists()
    assert not list(tmp_path.rglob("*.tmp"))
    done = subprocess.run([str(toonrig), "batch", str(manifest), "--dry-run"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert "quick: skip (up to date)" in done.stderr
    assert "slow1: solve and export" in done.stderr


def test_a_rig_saved_from_the_app_is_never_solved_over_silently(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    manifest = tmp_path / "m.csv"
    manifest.write_text(HEADER + f"{ref},{de},rigs/arm.rig.json,frames,1,svg,{FAST}\n")
    code, err = batch([manifest, "-q"], capsys)  # the rig's folder is made as needed
    assert code == 0, err
    rig_path = tmp_path / "rigs" / "arm.rig.json"
    data = json.loads(rig_path.read_text())
    pose = np.asarray([h["matrix"] for h in data["handles"]]) * 1.0
    pose[:, :, 2] += 5.0
    data["pose"] = {"transforms": pose.tolist()}  # what saving a pose in the app does
    rig_path.write_text(json.dumps(data))
    code, _ = batch([manifest, "-q"], capsys)
    job = json.loads((tmp_path / "m.report.json").read_text())["jobs"][0]
    assert code == 0 and (job["status"], job["rig_action"]) == ("done", "reused")
    assert load_rig(rig_path, allow_outside=True).pose is not None  # the animator's pose is kept
    manifest.write_text(manifest.read_text().replace(FAST, FAST + ";seed=7"))
    rig_path.write_text(json.dumps({**data, "pose": None}))  # saved again in the app
    code, _ = batch([manifest, "-q"], capsys)
    job = json.loads((tmp_path / "m.report.json").read_text())["jobs"][0]
    assert code == 1 and job["status"] == "failed" and "--force" in job["error"]
    assert json.loads(rig_path.read_text())["params"]["seed"] == 0
    code, _ = batch([manifest, "-q", "--force"], capsys)
    assert code == 0 and load_rig(rig_path, allow_outside=True).config.seed == 7


def test_a_task_lost_on_the_cluster_is_that_jobs_failure() -> None:
    from toonrig.core.batch.dask_engine import _result

    class KilledWorker(Exception):
        pass

    class Lost:
        def result(self):
            raise KilledWorker("attempted to run task toonrig-arm on 3 workers, all died\nmore")

    got = _result(Lost())
    assert got["status"] == "crashed"
    assert got["error"] == ("failed on the Dask cluster (KilledWorker: attempted to run task "
                            "toonrig-arm on 3 workers, all died)")


def test_one_file_exports_are_stamped_and_skipped_too(tmp_path, capsys) -> None:
    ref, de = example_pairs()["arm"]
    manifest = tmp_path / "m.csv"
    manifest.write_text(HEADER + f"{ref},{de},arm.rig.json,arm.json,2,lottie,{FAST}\n")
    assert batch([manifest, "-q"], capsys)[0] == 0
    lottie = json.loads((tmp_path / "arm.json").read_text())
    assert "layers" in lottie  # a Lottie document, written by toonrig export
    stamp = json.loads((tmp_path / "arm.batch.json").read_text())
    assert list(stamp["files"]) == ["arm.json"]
    assert batch([manifest, "-q"], capsys)[0] == 0
    assert statuses(tmp_path / "m.report.json") == {"arm": "skipped"}
    (tmp_path / "arm.json").write_text("{}")  # an output changed: exported again
    assert batch([manifest, "-q"], capsys)[0] == 0
    job = json.loads((tmp_path / "m.report.json").read_text())["jobs"][0]
    assert (job["status"], job["rig_action"]) == ("done", "reused")
    assert "layers" in json.loads((tmp_path / "arm.json").read_text())


def test_progress_is_a_bar_on_a_terminal_and_lines_otherwise() -> None:
    import io

    from toonrig.core.batch.report import Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    done = {"name": "arm", "status": "done", "seconds": 2.0, "handles": 3, "error": None}
    bad = {"name": "bad", "status": "failed", "seconds": 0.1, "error": "bad.svg: not XML"}
    tty = Terminal()
    bar = Progress(4, tty)
    bar.tick(2)
    bar.result(done, 1, 4)
    bar.result(bad, 2, 4)
    bar.close()
    text = tty.getvalue()
    assert "\r\033[K" in text and "[######......" in text and " 1/4  25%, 2 running" in text
    assert "2/4  50%" in text and "1 failed" in text and "left" in text
    assert "toonrig: batch [2/4] bad: failed in 0.1 s: bad.svg: not XML\n" in text
    assert "arm: done" not in text  # on a terminal only failures get a line of their own
    plain = io.StringIO()
    lines = Progress(4, plain)
    lines.tick(2)
    lines.result(done, 1, 4)
    lines.result(bad, 2, 4)
    assert plain.getvalue().splitlines() == [
        "toonrig: batch [1/4] arm: done in 2.0 s, 3 handles",
        "toonrig: batch [2/4] bad: failed in 0.1 s: bad.svg: not XML"]


HELPER_PROBE = """
import json, sys
from toonrig.core.solver import helper

def refuse(self):  # a helper would start here: say so, and cut in this process
    open(sys.argv[2], "w").write("started")
    return False

helper.Helper._start = refuse
if sys.argv[3] == "control":
    helper.disable = lambda: None
from toonrig.core.batch.child import run_request

run_request(json.loads(sys.argv[1]))
"""


@pytest.mark.parametrize("mode", ["batch", "control"])
def test_a_batch_job_solves_without_the_helper_process(tmp_path, mode) -> None:
    request = one_job(tmp_path, FAST + ";parallel_min_entries=0;parallel_min_seconds=0", "arm")
    request.update(stderr_path=str(tmp_path / "err.txt"),
                   result_path=str(tmp_path / "result.json"), memory_mb=0)
    marker = tmp_path / "helper.txt"
    subprocess.run([sys.executable, "-c", HELPER_PROBE, json.dumps(request), str(marker), mode],
                   check=True, timeout=300)
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "done"
    # jobs run side by side on the cores, and the memory limit must bound the whole job
    assert marker.exists() == (mode == "control")


@pytest.mark.parametrize("rows, said", [
    ("a.svg,b.svg,m.csv\n", "which is the manifest"),
    ("a.svg,b.svg,keys/c.svg\na.svg,keys/c.svg,r2.rig.json\n", "which is an input of m.csv:3"),
    ("a.svg,b.svg,c.rig.json,,,,\na.svg,c.rig.json,d.rig.json\n", "which is an input"),
    ("a.svg,b.svg,m.report.json\n", "which is the report"),
    ("a.svg,b.svg,r\x00.rig.json\n", "cannot be used"),
])
def test_no_job_writes_an_input_the_manifest_or_the_report(tmp_path, rows, said) -> None:
    (tmp_path / "m.csv").write_text("reference,deformed,rig\n" + rows)
    with pytest.raises(ManifestError, match=said):
        load_manifest(tmp_path / "m.csv", report=tmp_path / "m.report.json")


def test_no_job_writes_the_csv_a_toml_manifest_reads(tmp_path) -> None:
    (tmp_path / "inner.csv").write_text("reference,deformed,rig\na.svg,b.svg,inner.csv\n")
    (tmp_path / "m.toml").write_text('csv = "inner.csv"\n')
    with pytest.raises(ManifestError, match="inner.csv, which is the CSV the manifest reads"):
        load_manifest(tmp_path / "m.toml")


def test_a_row_whose_rig_is_its_export_says_so(tmp_path) -> None:
    (tmp_path / "m.csv").write_text("reference,deformed,rig,export,inbetweens\n"
                                    "a.svg,b.svg,x.rig.json,x.rig.json,2\n")
    with pytest.raises(ManifestError, match=r"m.csv:2 writes .*x.rig.json twice"):
        load_manifest(tmp_path / "m.csv")
