"""COLMAP's sparse models as colinear projects (docs/formats.md): the mirror
of ``colinear import colmap``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Tuple, Union

from . import _native
from ._util import guard_panics, positive
from .block import Block

__all__ = ["ColmapImport", "import_colmap"]

PathLike = Union[str, Path]


@dataclass(frozen=True)
class ColmapImport:
    """A COLMAP model written as a project: the ``block`` (loaded from it),
    the ``project`` and ``observations`` files, how the ``datum`` is held (in
    words, as the project's comment says), the control points ``left_out`` of
    the similarity (now check points) with their distance from the others'
    similarity, the ground points ``unplaced`` (neither in the model nor
    marked in two photos), the rigs of several sensors (``rigs_not_kept``,
    (rig id, sensors)), the 2D points without a 3D point (``untracked``) and
    the second 2D points of a 3D point in one image (``duplicates``), left
    out."""

    block: Block
    project: Path
    observations: Path
    datum: str
    left_out: Tuple[Tuple[str, float], ...]
    unplaced: Tuple[str, ...]
    rigs_not_kept: Tuple[Tuple[int, int], ...]
    untracked: int
    duplicates: int


@guard_panics
def import_colmap(
    model: PathLike,
    project: PathLike,
    *,
    sigma: float = 1.0,
    datum: Literal["colmap", "none"] = "colmap",
    fixed_cameras: bool = False,
    control: Optional[PathLike] = None,
    marks: Optional[PathLike] = None,
    crs: Optional[str] = None,
    force: bool = False,
) -> ColmapImport:
    """Writes the COLMAP sparse model in ``model`` (text or binary) as the
    project ``project`` and loads it.

    Parameters
    ----------
    model : str or Path
        The model's directory (cameras, images, points3D as .txt or .bin).
    project : str or Path
        The project file to write; its observations go beside it.
    sigma : float, default 1.0
        The sigma of an image point, pixels.
    datum : {'colmap', 'none'}, default 'colmap'
        Without control: held by the seven degrees of freedom COLMAP fixes (the first image fixed, the
        scale by one coordinate of the second), or not at all.
    fixed_cameras : bool, default False
        Hold the cameras fixed (else their focal length and the distortion
        terms of their COLMAP model are unknowns).
    control, marks : str or Path, optional
        Ground control and check points (CSV ``id,X,Y,Z[,role][,sX,sY,sZ]``)
        and their marks (CSV ``photo,point,x,y``, COLMAP's pixels): the model
        is brought onto them by a robust 7-parameter similarity and the
        control holds the datum.
    crs : str, optional
        The CRS of the control's coordinates (``"EPSG:32632"``), written as
        the project's ``crs``: it adjusts in a local frame and its results
        are in the CRS (docs/formats.md). Needs ``control``.
    force : bool, default False
        Let the project and its observations replace existing files that
        colinear did not write; a file of the model, the control or the
        marks is never replaced (docs/reliability.md).

    Returns
    -------
    ColmapImport
        The block and what the import did.
    """
    out = Path(project)
    obs, held, left, unplaced, rigs, untracked, duplicates = _native.import_colmap_model(
        str(model),
        str(out),
        positive(sigma, "sigma"),
        datum,
        not fixed_cameras,
        None if control is None else str(control),
        None if marks is None else str(marks),
        crs,
        bool(force),
    )
    return ColmapImport(Block.load(str(out)), out, Path(obs), held, tuple(left), tuple(unplaced), tuple(rigs), untracked, duplicates)
