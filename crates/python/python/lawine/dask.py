"""Ensembles and regional runs on a Dask distributed cluster.

    from dask.distributed import Client
    import lawine.dask
    client = Client("scheduler:8786")               # or Client(LocalCluster(n_workers=4))
    e = lawine.dask.ensemble(client, "myAva", "probAna.ini")
    e.probability["relAlr_null"]["prob"].data       # the same maps as lawine.ensemble, bit for bit

How the work is laid out:

* the driver (this process) checks every input of every member first, exactly as
  ``lawine ensemble`` does, so bad input fails here, before any task is sent;
* each member (one release scenario x simulation type x parameter set) is one task that runs
  the engine in the worker process (the GIL released, ``threads`` cores each: one by default,
  the parallelism comes from the workers' threads) and writes its outputs into
  ``avadir/Outputs/lawine`` as ``lawine ensemble`` writes them (a member already complete is
  skipped, so an interrupted ensemble resumes);
* per release scenario and simulation type, one reduction task on a worker gathers the members'
  peak fields (moved between workers, not through this process), computes the probability and
  statistics with the same code as ``lawine ensemble`` and writes them to
  ``avadir/Outputs/lawine/probability``; only these maps and the members' summaries come back;
* then the driver writes ``avadir/Outputs/lawine/report.html`` as ``lawine ensemble`` does (it
  reads the members' peak files for the maps; every member is complete by then, none runs
  again; ``report=False`` leaves it out).

The avalanche directory must be at the same path on every worker (a shared file system, as
on a cluster with a common home or project folder; always the case for a ``LocalCluster``).
A worker that dies loses nothing: Dask runs its tasks again on another worker, and the
results do not depend on where or in which order the tasks ran (each member is deterministic,
the reduction takes the members in job order). The same code runs on a laptop's
``LocalCluster`` and on a cluster of many machines: only the ``Client`` changes.
"""

from __future__ import annotations

import json
import os
import uuid
from typing import Any, Dict, List, Optional, Sequence

from distributed import Client

from . import STATS, Ensemble, Raster, Regional, Simulation, _dir_results, _lawine, _sets, read_raster

__all__ = ["ensemble", "regional"]


def _path(p: Optional[str]) -> Optional[str]:
    return None if p is None else os.path.abspath(os.fspath(p))


def _member(avadir, index, probana, ini, sets, force, threads):
    """Task: run job ``index`` of the ensemble in this worker; its peak field stays on the worker."""
    name, summary, files, field, geom, crs, ext = _lawine.ensemble_job(avadir, index, probana, ini, sets, force, threads)
    return {"index": index, "name": name, "summary": summary, "files": files, "field": field, "geom": geom, "crs": crs, "ext": ext}


def _reduce_group(out_dir, release, sim_type, peak_var, peak_lim, *members):
    """Task: the probability maps of one group from its members (in job order), written as
    ``lawine ensemble`` writes them and read back as :func:`lawine.ensemble` returns them."""
    m0 = members[0]
    paths = _lawine.probability_group(
        out_dir, release, sim_type, peak_var, peak_lim, [m["field"] for m in members], m0["geom"], m0["crs"], m0["ext"]
    )
    maps = {stat: read_raster(p) for stat, p in zip(STATS, paths)}
    return maps, [(m["index"], m["name"], m["summary"], m["files"]) for m in members]


def ensemble(
    client: Client,
    avadir: str,
    probana: Optional[str] = None,
    ini: Optional[str] = None,
    *,
    force: bool = False,
    threads: Optional[int] = 1,
    overrides: Optional[Dict[str, Any]] = None,
    report: bool = True,
    **keys: Any,
) -> Ensemble:
    """com1DFA's probability analysis of ``avadir`` on the cluster of ``client``: the same
    members, outputs and maps as :func:`lawine.ensemble` (and ``lawine ensemble``), bit for bit,
    and the same ``report.html`` (``report=False``: none).

    ``probana``, ``ini``, ``force``, ``overrides`` and ``keys`` as for :func:`lawine.ensemble`;
    ``threads``: cores per member (default 1; ``None``: all cores of the worker's machine).
    Raises :class:`lawine.LawineError` with the CLI's one-line message on bad input, before any
    task runs; a member that fails raises its error here once the others are done.
    """
    avadir = os.path.abspath(os.fspath(avadir))
    probana, ini = _path(probana), _path(ini)
    sets = _sets(overrides, keys)
    jobs, peak_var, peak_lim, out_dir, _source = _lawine.ensemble_plan(avadir, probana, ini, sets)
    run = uuid.uuid4().hex[:12]
    members = [
        client.submit(_member, avadir, i, probana, ini, sets, force, threads, key=f"lawine-member-{i}-{run}")
        for i in range(len(jobs))
    ]
    groups: Dict[tuple, List[int]] = {}
    for i, job in enumerate(jobs):
        groups.setdefault(tuple(job), []).append(i)
    reductions = [
        client.submit(
            _reduce_group, out_dir, rel, ty, peak_var, peak_lim, *[members[i] for i in idx], key=f"lawine-probability-{rel}-{ty}-{run}"
        )
        for (rel, ty), idx in groups.items()
    ]
    try:
        results = client.gather(reductions)
    finally:
        client.cancel(members + reductions)
    maps: Dict[str, Dict[str, Raster]] = {}
    sims = []
    for ((rel, ty), _), (group_maps, group_members) in zip(groups.items(), results):
        maps[f"{rel}_{ty}"] = group_maps
        sims.extend(group_members)
    sims.sort(key=lambda m: m[0])
    if report:
        # the local ensemble over the members just written: each is found complete and skipped
        # (never `force` here), the probability rasters are written again with the same bytes,
        # and the report is written as `lawine ensemble` writes it
        _lawine.ensemble(avadir, probana, ini, sets, 1, False, None)
    return Ensemble([Simulation(name, json.loads(summary), files) for _, name, summary, files in sims], maps)


def _directory(d, fields, ini, sets, force, threads):
    """Task: run one avalanche directory in this worker (a failure is a result, not an error)."""
    n, err, peaks = _lawine.regional_directory(d, fields, ini, sets, force, threads)
    return {"directory": d, "simulations": n, "error": err, "peaks": peaks}


def _reduce_regional(out, fields, methods, count_above, *dirs):
    """Task: merge every field of every directory (in name order) and write the table, as
    ``lawine regional`` does; the merged rasters read back."""
    merged = {}
    for f in fields:
        rasters = [(b, g, crs, ext) for r in dirs for (ff, b, g, crs, ext) in r["peaks"] if ff == f]
        if not rasters:
            continue
        paths = _lawine.regional_merge(out, f, list(methods), count_above, [(b, g) for b, g, _, _ in rasters], rasters[0][2], rasters[0][3])
        for m, p in zip(methods, paths):
            merged[f"{f}_{m}"] = read_raster(p)
    rows = [(r["directory"], r["simulations"], r["error"]) for r in dirs]
    _lawine.regional_summary(out, rows)
    return merged, rows


def regional(
    client: Client,
    root: str,
    fields: Sequence[str] = ("ppr",),
    merge: Sequence[str] = ("max",),
    count_above: float = 0.0,
    ini: Optional[str] = None,
    *,
    force: bool = False,
    threads: Optional[int] = 1,
    overrides: Optional[Dict[str, Any]] = None,
    **keys: Any,
) -> Regional:
    """Every avalanche directory under ``root`` on the cluster of ``client``, one task per
    directory (a failed directory is recorded, the others run on), the peak ``fields`` merged on
    a worker by each ``merge`` method into ``root/Outputs/lawine_regional``: the same files and
    the same return as :func:`lawine.regional`, bit for bit. Raises
    :class:`lawine.LawineError` for an empty root or a bad option before any task runs."""
    root = os.path.abspath(os.fspath(root))
    fields, merge = list(fields), list(merge)
    ini = _path(ini)
    sets = _sets(overrides, keys)
    dirs = _lawine.regional_check(root, fields, merge)
    run = uuid.uuid4().hex[:12]
    tasks = [
        client.submit(_directory, d, fields, ini, sets, force, threads, key=f"lawine-directory-{k}-{run}") for k, d in enumerate(dirs)
    ]
    out = os.path.join(root, "Outputs", "lawine_regional")
    red = client.submit(_reduce_regional, out, fields, merge, count_above, *tasks, key=f"lawine-regional-{run}")
    try:
        merged, rows = red.result()
    finally:
        client.cancel(tasks + [red])
    return Regional(_dir_results(rows), merged)
