"""One-line refusals from pydantic validation errors, driven by the study schema.

The field path, the keys allowed in a section and the union branches all come
from the models of :mod:`pipeline.schema`; only the wording of each kind of
error lives here.
"""

from __future__ import annotations

import types
import typing
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from rotorkernel import N_STATE

from .schema import StudyIn

#: Branch tags pydantic puts in an error location for primitive union members.
_PRIMITIVE_BRANCHES = ("str", "int", "float", "bool", "none")


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The schema models an annotation names (itself, or members of a union)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]
    return []


def _sections(model: type[BaseModel], prefix: str = "") -> dict[str, type[BaseModel]]:
    """Every section of the schema by dotted path ("" is the top level)."""
    out = {prefix: model}
    for name, field in model.model_fields.items():
        for sub in _models_in(field.annotation):
            out.update(_sections(sub, f"{prefix}.{name}" if prefix else name))
    return out


#: Dotted path -> schema model of that section.
SECTIONS = _sections(StudyIn)
#: Dotted path -> the keys allowed there.
ALLOWED_KEYS = {path: list(model.model_fields) for path, model in SECTIONS.items()}
#: Names pydantic gives the model branches of a union in an error location.
_MODEL_BRANCHES = frozenset(model.__name__ for model in SECTIONS.values())


def _is_branch(part: Any) -> bool:
    """Whether a pydantic location part names a union branch (``SRangeIn``, ``list[float]``, ...)."""
    return isinstance(part, str) and (part in _MODEL_BRANCHES or "[" in part or part in _PRIMITIVE_BRANCHES)


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _is_branch(part):
            continue
        else:
            out += f".{part}" if out else str(part)
    return out or "(top level)"


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: What a value of each union field may be, for a value that fits none of its branches.
_UNION_ALLOWED = {
    "grid.s": "must be {start, stop, step} or a list of numbers",
    "initial_state": f"must be 'static' or a list of {N_STATE} numbers (x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi)",
}


def _pick_error(errors: list[dict]) -> dict:
    """The error to report: the first one, unless it only says a union branch did not fit.

    A value of a union field (``grid.s``, ``initial_state``) that is the right
    kind for one branch should be judged by that branch (e.g. ``grid.s: [0.5, x]``
    by the list branch, not by "not a mapping").
    """
    first = errors[0]
    loc = first["loc"]
    if not (loc and _is_branch(loc[-1])):
        return first
    base = tuple(p for p in loc if not _is_branch(p))
    for e in errors:
        eloc = e["loc"]
        if tuple(p for p in eloc[: len(loc)] if not _is_branch(p)) != base:
            continue
        if not _is_branch(eloc[-1]):  # an error inside the branch that fits the value's kind
            return e
    return {**first, "type": "union_mismatch"}


def _number_hint(text: str) -> str:
    """A hint for a number that YAML read as text (quoted, or 1e-3, which YAML 1.1 takes for a string)."""
    t = text.strip().lower()
    try:
        float(t)
    except ValueError:
        return ""
    if "nan" in t or "inf" in t:
        return ""
    try:
        plain = yaml.safe_load(text)
    except yaml.YAMLError:
        plain = None
    if "e" in t and not isinstance(plain, (int, float)):
        m, _, e = t.partition("e")
        fixed = f"{m if '.' in m else m + '.0'}e{e if e[:1] in '+-' else '+' + e}"
        return f" (YAML reads {text} as text; write {fixed})"
    return " (it is text in the file: remove the quotes)"


def _allowed_phrase(kind: str, ctx: dict, where: str, value: Any, allowed_keys: dict[str, list[str]]) -> str:
    bound = next((ctx[k] for k in ("gt", "ge", "lt", "le") if k in ctx), None)
    if isinstance(bound, float) and bound.is_integer():
        bound = int(bound)
    if kind == "union_mismatch":
        return _UNION_ALLOWED.get(where, "has the wrong type")
    if kind in ("int_type", "int_from_float", "int_parsing"):
        return "must be an integer" + (_number_hint(value) if isinstance(value, str) else "")
    if kind in ("float_type", "float_parsing"):
        return "must be a number" + (_number_hint(value) if isinstance(value, str) else "")
    if kind == "finite_number":
        return "must be a finite number (not .nan or .inf)"
    if kind == "bool_type":
        return "must be true or false"
    if kind == "string_type":
        return "must be a string"
    if kind == "list_type":
        return "must be a list of numbers, e.g. [0.05, 0.1]"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        keys = allowed_keys.get(where)
        return "must be a mapping of keys" + (f"; allowed keys: {', '.join(keys)}" if keys else "")
    if kind == "greater_than":
        return f"must be > {bound}"
    if kind == "greater_than_equal":
        return f"must be >= {bound}"
    if kind == "less_than":
        return f"must be < {bound}"
    if kind == "less_than_equal":
        return f"must be <= {bound}"
    if kind in ("too_short", "too_long"):
        lo, hi = ctx.get("min_length"), ctx.get("max_length")
        if where == "report.s_window":
            return "must be a list of two numbers, low then high"
        if kind == "too_short":
            return f"must have at least {lo} value{'s' if lo != 1 else ''}"
        return f"must have at most {hi} value{'s' if hi != 1 else ''}"
    if kind == "literal_error":
        return f"must be {ctx.get('expected', 'one of the allowed values')}"
    return "invalid: " + (ctx.get("error") and str(ctx["error"]) or kind.replace("_", " "))


def pydantic_message(err: ValidationError, allowed_keys: dict[str, list[str]] = ALLOWED_KEYS) -> str:
    """The one-line refusal of a study that fails :class:`~pipeline.schema.StudyIn`."""
    e = _pick_error(err.errors())
    loc = e["loc"]
    where = _loc(loc)
    kind = e["type"]
    if kind == "extra_forbidden":
        parent = _loc(loc[:-1]) if len(loc) > 1 else ""
        key = loc[-1]
        keys = allowed_keys.get(parent, [])
        name = f"{parent}.{key}" if parent else (key if isinstance(key, str) else repr(key))
        return f"{name}: unknown key; allowed here: {', '.join(keys)}"
    if kind == "missing":
        return f"{where}: required key is missing"
    value = e.get("input")
    allowed = _allowed_phrase(kind, e.get("ctx") or {}, where, value, allowed_keys)
    if where == "initial_state" and kind != "finite_number":
        allowed = _UNION_ALLOWED["initial_state"]
    return f"{where} = {_short_repr(value)}: {allowed}"
