"""A sweep's result back from its output directory, without computing."""

from __future__ import annotations

from pathlib import Path

from ..errors import ParameterError
from ._points import points
from .amplitude import AmplitudeMap, map_from_records
from .diagram import BifurcationResult, bifurcation_from_records
from .store import SweepStore

__all__ = ["load_sweep"]


def load_sweep(out_dir: str | Path) -> BifurcationResult | AmplitudeMap:
    """Read a bifurcation sweep or amplitude map back from its directory (no simulation).

    Parameters
    ----------
    out_dir : str or Path
        The sweep's output directory.

    Notes
    -----
    Points not computed yet (an interrupted sweep) appear as failed with the error
    "not computed"; run the sweep again with the same directory to finish it.

    Raises
    ------
    ParameterError
        ``out_dir`` holds no sweep of this module.
    """
    spec = SweepStore.read_spec(out_dir)
    build = {"bifurcation": bifurcation_from_records, "amplitude_map": map_from_records}.get(spec.get("kind"))
    if build is None:
        raise ParameterError("out_dir", f"{out_dir} holds a {spec.get('kind')!r} sweep, not a bifurcation "
                             "or an amplitude map")
    with SweepStore(out_dir, spec) as store:
        records = [store.get(p) for p in points(spec)]
    return build(spec, records, Path(out_dir))
