"""Reading a study file: UTF-8 text, YAML with a safe loader that refuses duplicate keys."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..errors import StudyError


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate keys instead of keeping the last one."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":  # '<<: *anchor', merged by SafeLoader below
            continue
        key = loader.construct_object(key_node, deep=True)  # keys are small; deep shows a bad one whole
        mark = key_node.start_mark
        try:
            hash(key)
        except TypeError:
            raise StudyError(
                f"key {key!r} at line {mark.line + 1}: keys must be plain names, not lists or mappings"
            ) from None
        if key in seen:
            raise StudyError(f"duplicate key {key!r} at line {mark.line + 1}: each key may appear once")
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_study_file(path: Path) -> Any:
    """The parsed YAML of a study file; :class:`StudyError` (one line, naming the file) otherwise."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StudyError(f"study file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(f"study file {str(path)!r} cannot be read: {exc}") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise StudyError(f"{path}: YAML syntax error{where}: {problem}") from None
