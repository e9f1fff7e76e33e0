"""lawine.dask on a LocalCluster of two worker processes on the loopback interface: the same
members and maps as the local ensemble and regional run, bit for bit; a worker killed in the
middle of an ensemble loses no member; bad input refused before any task runs."""

import os
import shutil
import signal
import threading
import time

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

import lawine  # noqa: E402
import lawine.dask  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def probana(path, n, seed=12345):
    path.write_text(
        "[GENERAL]\npeakVar = ppr\npeakLim = 1.0\n[PROBRUN]\nvarParList = relTh|musamosat\n"
        "variationType = percent|percent\nvariationValue = 20|30\nsamplingStrategy = 1\nvarParType = float\n"
        f"nSample = {n}\nsampleMethod = latin\nsampleSeed = {seed}\n"
    )
    return str(path)


def same_maps(a, b):
    assert sorted(a) == sorted(b)
    for g in a:
        assert sorted(a[g]) == sorted(b[g]) == sorted(lawine.STATS)
        for stat in a[g]:
            x, y = a[g][stat], b[g][stat]
            assert (x.xll, x.yll, x.cell_size, x.crs_wkt) == (y.xll, y.yll, y.cell_size, y.crs_wkt)
            assert np.array_equal(x.data, y.data, equal_nan=True), (g, stat)


def probability_files(avadir):
    d = os.path.join(avadir, "Outputs", "lawine", "probability")
    return {f: open(os.path.join(d, f), "rb").read() for f in sorted(os.listdir(d)) if f.endswith((".asc", ".prj"))}


def test_the_dask_ensemble_equals_the_local_one_bit_for_bit(client, tmp_path):
    ava = lawine.topo("parabola", str(tmp_path / "ava"), cell_size=10.0, thickness=1.5)
    here = str(tmp_path / "local")
    shutil.copytree(ava, here)
    pa = probana(tmp_path / "probAna.ini", 6)
    loc = lawine.ensemble(here, pa, t_end=40, jobs=2)
    dist = lawine.dask.ensemble(client, ava, pa, t_end=40, report=False)
    assert [m.name for m in dist.members] == [m.name for m in loc.members] and len(loc.members) == 6
    assert len({m.name for m in dist.members}) == 6
    for a, b in zip(dist.members, loc.members):
        assert a.summary["max_ppr_kpa"] == b.summary["max_ppr_kpa"]
        assert a.summary["configuration"] == b.summary["configuration"]
        assert os.path.dirname(a.files[0]).startswith(os.path.abspath(ava))
    same_maps(dist.probability, loc.probability)
    # the rasters written by the reduction on a worker are the CLI's files, byte for byte
    assert probability_files(ava) == probability_files(here)

    # and the maps are not trivially equal: some cells are certain, some uncertain
    p = dist.probability["relParabola_null"]["prob"].data
    assert (p == 1).any() and ((p > 0) & (p < 1)).any()
    # a second call finds every member complete and gives the same maps; with the report
    # (the default), written by the driver as the local ensemble writes it, no member runs again
    report = os.path.join(ava, "Outputs", "lawine", "report.html")
    assert not os.path.exists(report)
    stamps = {f: os.stat(f).st_mtime_ns for m in dist.members for f in m.files}
    again = lawine.dask.ensemble(client, ava, pa, t_end=40)
    same_maps(again.probability, loc.probability)
    assert {f: os.stat(f).st_mtime_ns for f in stamps} == stamps
    assert probability_files(ava) == probability_files(here)
    for d in (ava, here):
        with open(os.path.join(d, "Outputs", "lawine", "report.html"), encoding="utf-8") as f:
            html = f.read()
        assert "Ensemble: probability maps" in html
        assert all(m.name in html for m in loc.members)


def test_a_worker_killed_mid_run_loses_no_member(client, tmp_path):
    ava = lawine.topo("parabola", str(tmp_path / "ava"), cell_size=10.0, thickness=1.5)
    here = str(tmp_path / "local")
    shutil.copytree(ava, here)
    pa = probana(tmp_path / "probAna.ini", 8, seed=7)
    loc = lawine.ensemble(here, pa, t_end=120, jobs=2)
    pids = client.run(os.getpid)
    box = {}

    def go():
        try:
            box["e"] = lawine.dask.ensemble(client, ava, pa, t_end=120)
        except BaseException as e:  # noqa: BLE001 - handed to the test below
            box["err"] = e

    t = threading.Thread(target=go)
    t.start()
    out = os.path.join(ava, "Outputs", "lawine")
    done = lambda: len([f for f in os.listdir(out) if f.endswith("_summary.json")]) if os.path.isdir(out) else 0  # noqa: E731
    # wait until a member is complete and another one is running, then kill the worker running it
    victim = None
    t0 = time.monotonic()
    while victim is None and time.monotonic() - t0 < 60:
        if done() >= 1:
            for addr, keys in client.processing().items():
                if any("lawine-member" in str(k) for k in keys) and addr in pids:
                    victim = addr
                    break
        time.sleep(0.02)
    assert victim is not None, "no member was running"
    complete_at_kill = done()
    os.kill(pids[victim], signal.SIGKILL)
    t.join(180)
    assert not t.is_alive()
    assert "err" not in box, box.get("err")
    assert complete_at_kill < 8, "the kill came after the last member"
    e = box["e"]
    assert [m.name for m in e.members] == [m.name for m in loc.members] and len(e.members) == 8
    same_maps(e.probability, loc.probability)
    # the killed worker is gone (its nanny started a new process)
    new = client.run(os.getpid)
    assert pids[victim] not in new.values()


def regional_root(base):
    root = base / "region"
    root.mkdir()
    lawine.topo("parabola", str(root / "a_parabola"), cell_size=10.0, thickness=1.5)
    lawine.topo("inclined", str(root / "b_inclined"), cell_size=10.0, thickness=1.0)
    (root / "c_broken" / "Inputs").mkdir(parents=True)
    return str(root)


def test_the_dask_regional_run_equals_the_local_one_bit_for_bit(client, tmp_path):
    root = regional_root(tmp_path)
    here = str(tmp_path / "local_region")
    shutil.copytree(root, here)
    kw = dict(fields=("ppr", "pft"), merge=("max", "count"), count_above=1.0, t_end=40)
    loc = lawine.regional(here, **kw)
    dist = lawine.dask.regional(client, root, **kw)
    assert [r["status"] for r in dist.results] == [r["status"] for r in loc.results] == ["ok", "ok", "failed"]
    assert [r["simulations"] for r in dist.results] == [r["simulations"] for r in loc.results] == [1, 1, 0]
    assert dist.results[2]["error"].replace(root, "ROOT") == loc.results[2]["error"].replace(here, "ROOT") != ""
    assert sorted(dist.merged) == sorted(loc.merged) == ["pft_count", "pft_max", "ppr_count", "ppr_max"]
    for k in dist.merged:
        assert np.array_equal(dist.merged[k].data, loc.merged[k].data, equal_nan=True), k
        assert (dist.merged[k].xll, dist.merged[k].yll) == (loc.merged[k].xll, loc.merged[k].yll)
    # the merge itself, against numpy: each directory's peak raster put onto the merged grid
    m = dist.merged["ppr_max"]
    placed = []
    for d in ("a_parabola", "b_inclined"):
        pdir = os.path.join(root, d, "Outputs", "lawine", "peakFiles")
        p = lawine.read_raster(os.path.join(pdir, next(f for f in os.listdir(pdir) if f.endswith("_ppr.asc"))))
        full = np.full(m.data.shape, np.nan)
        i0 = int(round((p.xll - m.xll) / m.cell_size))
        j0 = m.data.shape[0] - int(round((p.yll - m.yll) / m.cell_size)) - p.data.shape[0]  # rows from the north
        full[j0 : j0 + p.data.shape[0], i0 : i0 + p.data.shape[1]] = p.data
        placed.append(full)
    # the inclined plane's raster is smaller than the merged grid: its placement is exercised
    assert p.data.shape != m.data.shape
    assert np.array_equal(np.fmax(placed[0], placed[1]), m.data, equal_nan=True)
    above = sum(np.where(np.isfinite(p) & (p > 1.0), 1.0, 0.0) for p in placed)
    assert np.array_equal(above, dist.merged["ppr_count"].data) and above.max() == 2
    for f in sorted(os.listdir(os.path.join(here, "Outputs", "lawine_regional"))):
        if f.startswith("merged_"):
            x = open(os.path.join(root, "Outputs", "lawine_regional", f), "rb").read()
            y = open(os.path.join(here, "Outputs", "lawine_regional", f), "rb").read()
            assert x == y, f


def test_bad_input_is_refused_before_any_task_runs(client, tmp_path):
    ava = lawine.topo("parabola", str(tmp_path / "ava"), cell_size=10.0, thickness=1.5)
    bad = tmp_path / "bad.ini"
    bad.write_text("[PROBRUN]\nvarParList = frobnicate\nvariationType = percent\nvariationValue = 10\nvarParType = float\n")
    with pytest.raises(lawine.LawineError) as e:
        lawine.dask.ensemble(client, ava, str(bad))
    assert "frobnicate" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(lawine.LawineError) as e:
        lawine.dask.ensemble(client, ava, probana(tmp_path / "pa.ini", 4), mu=-1)
    assert "mu" in str(e.value)
    assert not os.path.exists(os.path.join(ava, "Outputs", "lawine"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(lawine.LawineError) as e:
        lawine.dask.regional(client, str(empty))
    assert "no avalanche directory" in str(e.value)
    with pytest.raises(lawine.LawineError) as e:
        lawine.dask.regional(client, str(tmp_path), merge=("median",))
    assert "median" in str(e.value)
    # nothing reached the workers
    assert not client.has_what() or all(not v for v in client.has_what().values())
