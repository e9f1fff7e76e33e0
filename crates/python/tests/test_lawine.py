"""The Python package against the CLI: the same simulation and files, numpy peak fields with
their georeferencing, the mass log, overrides, the cloud, errors as LawineError with the CLI's
one-line message, and the GIL released while simulating."""

import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import lawine

LAWINE = os.environ.get("LAWINE_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "..", "target", "release", "lawine"))


@pytest.fixture()
def ava(tmp_path):
    return lawine.topo("parabola", str(tmp_path / "ava"), cell_size=10.0, thickness=1.5)


def test_run_returns_the_peak_fields_as_numpy_arrays_with_their_georeferencing(ava):
    sims = lawine.run(ava, t_end=60)
    assert len(sims) == 1
    s = sims[0]
    assert s.summary["status"] == "ok" and s.summary["simulation"] == s.name
    ppr = s.peak["ppr"]
    dems = [f for f in os.listdir(os.path.join(ava, "Inputs")) if f.endswith(".asc")]
    dem = lawine.read_raster(os.path.join(ava, "Inputs", dems[0]))
    assert ppr.data.ndim == 2 and ppr.cell_size == 10.0
    assert np.nanmax(ppr.data) == pytest.approx(s.summary["max_ppr_kpa"], rel=1e-6)
    assert np.isnan(ppr.data).any() and (ppr.data[np.isfinite(ppr.data)] >= 0).all()
    assert ppr.data.shape == dem.data.shape and ppr.xll == dem.xll and ppr.yll == dem.yll
    m = s.mass_log
    assert list(m)[:4] == ["time", "current", "entrained", "detrained"]
    assert m["current"][0] == pytest.approx(s.summary["release_mass_kg"], rel=1e-9)


def test_the_same_run_as_the_cli_bit_for_bit(ava, tmp_path):
    a = lawine.run(ava, t_end=40)[0]
    other = os.path.join(str(tmp_path), "cli")
    lawine.topo("parabola", other, cell_size=10.0, thickness=1.5)
    r = subprocess.run([LAWINE, "run", other, "--set", "t_end=40", "-q", "--no-report"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    ours = sorted(p for p in a.files if "peakFiles" in p)
    assert len(ours) >= 3
    for p in ours:
        theirs = os.path.join(other, "Outputs", "lawine", "peakFiles", os.path.basename(p))
        with open(p, "rb") as x, open(theirs, "rb") as y:
            assert x.read() == y.read(), p


def test_keys_and_the_cloud(ava):
    s = lawine.run(ava, t_end=60, psa=True, overrides={"samosat_medium.mu": 0.2})[0]
    assert s.summary["configuration"]["psa"] is True
    assert s.summary["configuration"]["samosat_medium"]["mu"] == 0.2
    assert "psa" in s.summary and s.summary["psa"]["snow_suspended_kg"] > 0
    for k in ("psa_ppr", "psa_pft", "psa_pfv", "psa_pden", "psa_dep"):
        assert k in s.peak and s.peak[k].cell_size == 10.0
    assert "cloud_snow" in s.mass_log


def test_errors_are_lawine_errors_with_the_cli_message(ava, tmp_path):
    with pytest.raises(lawine.LawineError) as e:
        lawine.run(ava, psa=True, psa_cfl=1.5)
    msg = str(e.value)
    assert "psa_cfl" in msg and "must be" in msg and "\n" not in msg
    r = subprocess.run([LAWINE, "run", ava, "--set", "psa=true", "--set", "psa_cfl=1.5"], capture_output=True, text=True)
    assert r.returncode == 1 and msg in r.stderr
    with pytest.raises(lawine.LawineError):
        lawine.run(str(tmp_path / "nowhere"))
    with pytest.raises(lawine.LawineError):
        lawine.topo("volcano", str(tmp_path / "x"))


def test_the_gil_is_released_while_simulating(ava):
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=tick)
    t.start()
    t0 = time.monotonic()
    lawine.run(ava, t_end=200, force=True)
    t1 = time.monotonic()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 < x < t1]
    # the other thread ran all along: ticks at most ~50 ms apart while lawine simulated
    assert t1 - t0 > 0.1 and len(during) > 5
    assert max(np.diff(during)) < 0.25


def test_ensemble_returns_members_and_probability_maps(tmp_path):
    ava = lawine.topo("parabola", str(tmp_path / "ens"), cell_size=10.0, thickness=1.5)
    pa = tmp_path / "probAna.ini"
    pa.write_text(
        "[GENERAL]\npeakVar = ppr\npeakLim = 1.0\n[PROBRUN]\nvarParList = relTh\nvariationType = percent\n"
        "variationValue = 20\nsamplingStrategy = 1\nvarParType = float\nnSample = 4\nsampleMethod = latin\nsampleSeed = 12345\n"
    )
    e = lawine.ensemble(ava, str(pa), t_end=40, jobs=2)
    assert len(e.members) == 4
    assert len({m.name for m in e.members}) == 4
    assert len(e.probability) == 1
    maps = next(iter(e.probability.values()))
    for stat in ("prob", "mean", "min", "max", "p05", "p95"):
        assert stat in maps, stat
    p = maps["prob"].data
    finite = p[np.isfinite(p)]
    assert finite.size > 0 and (finite >= 0).all() and (finite <= 1).all() and (finite == 1).any()
    # the mean lies between the min and the max wherever the flow was
    mean, lo, hi = maps["mean"].data, maps["min"].data, maps["max"].data
    ok = np.isfinite(mean) & np.isfinite(lo) & np.isfinite(hi)
    assert ok.any() and (lo[ok] <= mean[ok] + 1e-12).all() and (mean[ok] <= hi[ok] + 1e-12).all()
    with pytest.raises(lawine.LawineError) as err:
        bad = tmp_path / "bad.ini"
        bad.write_text("[PROBRUN]\nvarParList = frobnicate\nvariationType = percent\nvariationValue = 10\nvarParType = float\n")
        lawine.ensemble(ava, str(bad))
    assert "frobnicate" in str(err.value)
