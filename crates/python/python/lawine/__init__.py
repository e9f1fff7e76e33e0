"""lawine: fast, trustworthy snow-avalanche simulations from Python.

    import lawine
    sims = lawine.run("myAva", psa=True)          # every simulation of the directory
    sims[0].peak["ppr"].data                      # numpy array, row 0 north, NaN where never reached

Runs exactly what ``lawine run DIR`` runs (the same files under ``DIR/Outputs/lawine``, the
same simulation names and the same one-line errors, raised as :class:`LawineError`), with the
GIL released while it simulates. Keyword arguments are configuration keys
(docs/configuration.md), as ``--set`` gives them; nested keys go in ``overrides``
(``overrides={"samosat_small.mu": 0.2}``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from . import _lawine
from ._lawine import LawineError

__version__ = _lawine.__version__
__all__ = ["run", "ensemble", "regional", "topo", "read_raster", "Raster", "Simulation", "Ensemble", "Regional", "LawineError", "dask"]


def __getattr__(name: str):
    # `lawine.dask` on first use: it needs dask.distributed, the rest of the package does not
    if name == "dask":
        import importlib

        return importlib.import_module(".dask", __name__)
    raise AttributeError(f"module 'lawine' has no attribute {name!r}")


@dataclass
class Raster:
    """A georeferenced raster: ``data`` (nrows x ncols, row 0 north, NaN for nodata), the
    lower-left corner ``(xll, yll)`` and ``cell_size`` [m], the CRS as WKT ('' if unknown)."""

    data: np.ndarray
    xll: float
    yll: float
    cell_size: float
    crs_wkt: str

    @property
    def extent(self):
        """(xmin, xmax, ymin, ymax) of the cells' edges [m], e.g. for matplotlib's imshow."""
        nrows, ncols = self.data.shape
        return (self.xll, self.xll + ncols * self.cell_size, self.yll, self.yll + nrows * self.cell_size)


def read_raster(path: str) -> Raster:
    """Read an ESRI ASCII grid or a GeoTIFF as lawine writes them."""
    vals, ncols, nrows, xll, yll, csz, wkt = _lawine.read_raster(os.fspath(path))
    data = np.asarray(vals, dtype=float).reshape(nrows, ncols)
    return Raster(data, xll, yll, csz, wkt)


def _peak_key(path: str) -> Optional[str]:
    """`ppr` for ..._dfa_ppr.asc, `psa_ppr` for ..._psa_ppr.asc."""
    stem = os.path.splitext(os.path.basename(path))[0]
    for model in ("dfa", "psa"):
        tag = f"_{model}_"
        if tag in stem:
            res = stem.rsplit(tag, 1)[1]
            return res if model == "dfa" else f"psa_{res}"
    return None


@dataclass
class Simulation:
    """One simulation of a run: its name, summary (the summary JSON as a dict), the files it
    wrote, its peak rasters by result (``ppr``, ``pft``, ``pfv``; with the cloud also
    ``psa_ppr``, ``psa_pft``, ``psa_pfv``, ``psa_pden``, ``psa_dep``) and its mass log."""

    name: str
    summary: Dict[str, Any]
    files: List[str]
    _peak: Dict[str, Raster] = field(default_factory=dict, repr=False)

    @property
    def peak(self) -> Dict[str, Raster]:
        """The peak rasters (read on first use)."""
        if not self._peak:
            for f in self.files:
                if os.path.basename(os.path.dirname(f)) == "peakFiles" and f.endswith((".asc", ".tif")):
                    k = _peak_key(f)
                    if k is not None:
                        self._peak[k] = read_raster(f)
        return self._peak

    @property
    def mass_log(self) -> Dict[str, np.ndarray]:
        """The mass log by column (``time``, ``current``, ``entrained``, ``detrained``; with the
        cloud also its columns) [s, kg]."""
        path = next(f for f in self.files if os.path.basename(f).startswith("mass_"))
        with open(path) as fh:
            names = [c.strip() for c in fh.readline().split(",")]
        cols = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return {n: cols[:, k] for k, n in enumerate(names)}


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise LawineError(f"configuration: cannot pass {v!r} ({type(v).__name__}) as a key value — use a number, a bool, a string or a list")


def _sets(overrides: Optional[Dict[str, Any]], keys: Dict[str, Any]) -> List[str]:
    """The ``--set key=value`` strings of keyword arguments and ``overrides``."""
    return [f"{k}={_toml(v)}" for k, v in {**(overrides or {}), **keys}.items()]


def run(
    avadir: str,
    ini: Optional[str] = None,
    *,
    jobs: int = 1,
    force: bool = False,
    threads: Optional[int] = None,
    overrides: Optional[Dict[str, Any]] = None,
    **keys: Any,
) -> List[Simulation]:
    """Run every simulation of the avalanche directory ``avadir`` (``lawine run``).

    ``ini``: a com1DFA ``.ini`` override file; ``keys`` and ``overrides``: configuration keys
    (``mu=0.2``, ``psa=True``, ``overrides={"samosat_small.mu": 0.2}``); ``jobs``: simulations
    at a time (same results); ``force``: redo complete simulations. Returns one
    :class:`Simulation` per release scenario and simulation type; raises :class:`LawineError`
    with the CLI's one-line message on bad input.
    """
    sets = _sets(overrides, keys)
    out = _lawine.run(os.fspath(avadir), None if ini is None else os.fspath(ini), sets, jobs, force, threads)
    return [Simulation(name, json.loads(summary), files) for name, summary, files in out]


#: the maps of a probability analysis per group, in the order lawine writes them
STATS = ("prob", "mean", "min", "max", "p05", "p95")


@dataclass
class Ensemble:
    """A probability analysis: its ``members`` (one :class:`Simulation` each) and its maps,
    ``probability[<release>_<simType>][stat]`` with ``stat`` one of ``prob`` (the fraction of
    members whose peak field exceeds the limit), ``mean``, ``min``, ``max``, ``p05``, ``p95``."""

    members: List[Simulation]
    probability: Dict[str, Dict[str, Raster]]


def ensemble(
    avadir: str,
    probana: Optional[str] = None,
    ini: Optional[str] = None,
    *,
    jobs: int = 1,
    force: bool = False,
    threads: Optional[int] = None,
    overrides: Optional[Dict[str, Any]] = None,
    **keys: Any,
) -> Ensemble:
    """com1DFA's probability analysis of ``avadir`` (``lawine ensemble``): ``probana`` a
    probAnaCfg ``.ini`` (default: the ``[probana]`` table of lawine.toml, else probAna's
    defaults); the other arguments as for :func:`run`. Same seed, same maps, for any ``jobs``."""
    sets = _sets(overrides, keys)
    out = _lawine.ensemble(
        os.fspath(avadir),
        None if probana is None else os.fspath(probana),
        None if ini is None else os.fspath(ini),
        sets,
        jobs,
        force,
        threads,
    )
    members = [Simulation(name, json.loads(summary), files) for name, summary, files in out]
    pdir = os.path.join(os.fspath(avadir), "Outputs", "lawine", "probability")
    maps: Dict[str, Dict[str, Raster]] = {}
    for f in sorted(os.listdir(pdir)) if os.path.isdir(pdir) else []:
        stem, ext = os.path.splitext(f)
        if ext not in (".asc", ".tif"):
            continue
        if "_prob_" in stem:
            group, stat = stem.split("_prob_", 1)[0], "prob"
        else:
            # <release>_<simType>_<peakVar>_<stat>
            parts = stem.rsplit("_", 2)
            if len(parts) != 3 or parts[2] not in STATS:
                continue
            group, stat = parts[0], parts[2]
        maps.setdefault(group, {})[stat] = read_raster(os.path.join(pdir, f))
    return Ensemble(members, maps)


@dataclass
class Regional:
    """A regional run: ``results``, one dict per avalanche directory in name order
    (``directory``, ``status`` ``ok`` or ``failed``, ``simulations``, ``error``), and the
    ``merged`` rasters by ``<field>_<method>`` (e.g. ``ppr_max``)."""

    results: List[Dict[str, Any]]
    merged: Dict[str, Raster]


def _dir_results(rows) -> List[Dict[str, Any]]:
    return [
        {"directory": d, "status": "failed" if e else "ok", "simulations": n, "error": e or ""}
        for d, n, e in rows
    ]


def regional(
    root: str,
    fields=("ppr",),
    merge=("max",),
    count_above: float = 0.0,
    ini: Optional[str] = None,
    *,
    force: bool = False,
    threads: Optional[int] = None,
    overrides: Optional[Dict[str, Any]] = None,
    **keys: Any,
) -> Regional:
    """Every avalanche directory under ``root`` (``lawine regional ROOT``): each run as
    :func:`run` runs it (a failure recorded, the others run on), the peak ``fields`` (ppr, pft,
    pfv) merged onto one grid by each ``merge`` method (max, min, sum, count of values above
    ``count_above``) into ``root/Outputs/lawine_regional``. Raises :class:`LawineError` for an
    empty root or a bad option."""
    fields, merge = list(fields), list(merge)
    rows = _lawine.regional(os.fspath(root), fields, merge, count_above, None if ini is None else os.fspath(ini), _sets(overrides, keys), force, threads)
    out = os.path.join(os.fspath(root), "Outputs", "lawine_regional")
    merged: Dict[str, Raster] = {}
    for f in fields:
        for m in merge:
            for ext in (".asc", ".tif"):
                p = os.path.join(out, f"merged_{f}_{m}{ext}")
                if os.path.isfile(p):
                    merged[f"{f}_{m}"] = read_raster(p)
    return Regional(_dir_results(rows), merged)


def topo(kind: str, out: str, cell_size: float = 5.0, thickness: float = 1.0) -> str:
    """Write a generated avalanche directory (``lawine topo``): kind ``inclined``,
    ``parabola``, ``helix``, ``bowl``, ``flat``, ``hockey`` or ``pyramid``. Returns ``out``."""
    _lawine.topo(kind, os.fspath(out), cell_size, thickness)
    return os.fspath(out)
