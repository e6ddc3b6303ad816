"""The study's ``census`` section and band fraction: from the validated schema to frozen settings."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rotorkernel.bands import BandSettings
from rotorkernel.starts import StartBox

from .census import Census
from .compare import PublishedTable, load_published, published_from_data
from .errors import StudyError
from .schema import CensusIn

#: Key of the k-band fraction inside the study's ``classify`` section.
BAND_KEY = "band_fraction"


def census_settings(raw: CensusIn | None) -> Census | None:
    """The frozen :class:`Census` of a validated ``census`` section (None without one)."""
    if raw is None:
        return None
    directions = tuple(raw.directions)
    if "up" not in directions or len(set(directions)) != len(directions):
        raise StudyError(f"census.directions = {list(directions)}: must list 'up' (the study's sweep) "
                         "and optionally 'down', each once")
    b = raw.box
    try:
        box = StartBox(b.housing_position, b.housing_velocity, b.disk_position, b.disk_velocity,
                       (float(b.eps_range[0]), float(b.eps_range[1])), b.perturbed, b.perturbation)
    except ValueError as exc:
        raise StudyError(f"census.box: {exc}") from None
    return Census(tuple(d for d in ("up", "down") if d in directions), raw.ensemble.size, raw.ensemble.seed,
                  box, raw.extend_revs)


def published_setting(value: str | dict | None, base: Path | None) -> PublishedTable | None:
    """The table ``report.published`` names: a JSON file (relative to the study file's folder,
    ``base``; the working directory without one), or the table's data itself (a stored study)."""
    if value is None:
        return None
    if isinstance(value, dict):
        try:
            return published_from_data(value)
        except ValueError as exc:
            raise StudyError(f"report.published: not a published table ({exc})") from None
    path = Path(value) if base is None else Path(base) / value
    if not path.is_file():
        where = "the study file's folder" if base is not None else "the working directory"
        raise StudyError(f"report.published = {value!r}: no such file (relative to {where})")
    try:
        return load_published(path)
    except (OSError, ValueError) as exc:
        raise StudyError(f"report.published = {value!r}: not a published table ({exc})") from None


def band_settings(classify: dict[str, Any]) -> tuple[BandSettings, dict[str, Any]]:
    """(band settings, the other classify keys) of a study's ``classify`` section."""
    rest = {k: v for k, v in classify.items() if k != BAND_KEY}
    if BAND_KEY not in classify:
        return BandSettings(), rest
    value = classify[BAND_KEY]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(f"classify.{BAND_KEY} = {value!r}: must be a number in (0, 1)")
    try:
        return BandSettings(fraction=float(value)), rest
    except ValueError:
        raise StudyError(f"classify.{BAND_KEY} = {value!r}: must be a number in (0, 1)") from None
