"""The analysis of a run directory, done once: what the report, the reproduction and
``granratchet validate``'s printed table all read.

:func:`analyse` loads every stored run under a directory (:func:`validation.store.load_runs`)
and derives, in this order: the N -> infinity limits (:func:`validation.limit.limits_from_records`),
the comparisons of every engine pair and of every limit against master
(:func:`validation.limit.every_comparison`), the ladder of descriptions per point and its
findings (:mod:`validation.ladder`), the Figs. 2-4 series (:func:`validation.figures.alpha_series`)
and each regime map's points and comparisons (:func:`validation.regime_map.map_data`, on the
runs stored under the map's directory). Presentation (:mod:`validation.report`,
:mod:`validation.reproduction`, :mod:`validation.figures`) reads an :class:`Analysis` instead
of loading, comparing and fitting the runs again.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import figures, ladder, regime_map
from .limit import every_comparison, limits_from_records
from .store import load_runs


@dataclass(frozen=True)
class MapAnalysis:
    """One regime map: its directory, its points (placed, with what the runs measured), its engine
    pairs and their comparisons (:func:`validation.regime_map.map_data`)."""

    directory: Path
    points: list
    pairs: list
    comparisons: list


@dataclass(frozen=True)
class Analysis:
    """Everything the presentation of a run directory reads (module docstring)."""

    root: Path
    records: list        #: :class:`validation.store.RunRecord`, every finished run
    errors: list         #: the failed runs' error records
    manifests: list      #: the sweeps' manifests
    limits: list         #: :func:`validation.limit.limits_from_records`
    comparisons: list    #: every engine pair, then every limit against master
    ladder: list         #: :func:`validation.ladder.ladders`: per point, the rungs of each observable
    findings: list       #: :func:`validation.ladder.findings`: the sentences the report opens with
    series: dict         #: :func:`validation.figures.alpha_series`: the Figs. 3-4 points per eps^2
    maps: list           #: :class:`MapAnalysis` per regime map, in directory order


def analyse(root) -> Analysis:
    """The :class:`Analysis` of every run stored under ``root`` (a directory)."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"no such run directory: {root}")
    records, errors, manifests = load_runs(root)
    limits = limits_from_records(records)
    points = ladder.ladders(records, limits)
    maps = []
    for directory in regime_map.find_maps(root):
        mine = [r for r in records if directory in r.h5_path.parents]
        maps.append(MapAnalysis(directory, *regime_map.map_data(directory, mine)))
    return Analysis(root=root, records=records, errors=errors, manifests=manifests, limits=limits,
                    comparisons=every_comparison(records, limits), ladder=points,
                    findings=ladder.findings(points), series=figures.alpha_series(records, manifests, limits),
                    maps=maps)
