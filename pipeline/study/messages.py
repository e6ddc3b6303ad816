"""One-line refusals from pydantic validation errors, driven by the study schema.

The field path comes from each error's location, the keys allowed in a section
and the union branches from the models of the schema (:class:`pipeline.study.study.Study`
and the sections of :mod:`pipeline.study.schema`); only the wording of each kind of
error lives here. A validator's own refusal (a ``ValueError``) is written
relative to its field and gets the path in front.
"""

from __future__ import annotations

import types
import typing
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from rotorkernel import N_STATE


#: Branch tags pydantic puts in an error location for primitive union members.
_PRIMITIVE_BRANCHES = ("str", "int", "float", "bool", "none")


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The schema models an annotation names (itself, members of a union, an annotated model)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    if typing.get_origin(annotation) is typing.Annotated:
        return _models_in(typing.get_args(annotation)[0])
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


class Schema:
    """What the messages need to know of a schema: the keys of each section and the union branches."""

    def __init__(self, root: type[BaseModel]) -> None:
        sections = _sections(root)
        #: Dotted path -> the keys allowed there.
        self.allowed_keys = {path: list(model.model_fields) for path, model in sections.items()}
        #: Names pydantic gives the model branches of a union in an error location.
        self.branches = frozenset(model.__name__ for model in sections.values())

    def is_branch(self, part: Any) -> bool:
        """Whether a location part names a union branch (``SRange``, ``literal['static']``, ...)."""
        return isinstance(part, str) and (part in self.branches or "[" in part or part in _PRIMITIVE_BRANCHES)

    def path(self, loc: tuple) -> str:
        """The dotted field path of an error location (``grid.s[1]``), union branches left out."""
        out = ""
        for part in loc:
            if isinstance(part, int):
                out += f"[{part}]"
            elif not self.is_branch(part):
                out += f".{part}" if out else str(part)
        return out or "(top level)"


def _short_repr(value: Any, limit: int = 80) -> str:
    text = repr(list(value) if isinstance(value, tuple) else value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: What a value of each union field may be, for a value that fits none of its branches.
_UNION_ALLOWED = {
    "grid.s": "must be {start, stop, step} or a list of numbers",
    "initial_state": f"must be 'static' or a list of {N_STATE} numbers (x0, vx0, y0, vy0, x2, vx2, y2, vy2, eps, phi)",
}


def _pick_error(errors: list[dict], schema: Schema) -> dict:
    """The error to report of one union field: one inside the branch that fits the value's kind,
    or, when no branch fits, a mismatch of the whole union.

    A value of a union field (``grid.s``, ``initial_state``) that is the right
    kind for one branch is judged by that branch (e.g. ``grid.s: [0.5, x]`` by
    the list branch, not by "not a mapping").
    """
    inside = [e for e in errors if not schema.is_branch(e["loc"][-1])]
    return inside[0] if inside else {**errors[0], "type": "union_mismatch"}


def _picked_errors(errors: list[dict], schema: Schema) -> list[dict]:
    """One error per problem, in pydantic's order: each error, and one per union field; a list's
    length is not judged when its items are refused."""
    def inside(e: dict) -> bool:
        loc = e["loc"]
        return any(len(o["loc"]) > len(loc) and o["loc"][:len(loc)] == loc for o in errors)

    groups: dict[tuple, list[dict]] = {}
    for n, e in enumerate(errors):
        if e["type"] in ("too_short", "too_long") and inside(e):
            continue
        loc = e["loc"]
        branch = next((i for i, part in enumerate(loc) if schema.is_branch(part)), None)
        groups.setdefault(("error", n) if branch is None else ("union", loc[:branch]), []).append(e)
    return [group[0] if key[0] == "error" else _pick_error(group, schema) for key, group in groups.items()]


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
    if kind in ("list_type", "tuple_type"):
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


def _message(e: dict, schema: Schema) -> str:
    loc = e["loc"]
    where = schema.path(loc)
    kind = e["type"]
    if kind == "extra_forbidden":
        parent = schema.path(loc[:-1]) if len(loc) > 1 else ""
        key = loc[-1]
        keys = schema.allowed_keys.get(parent, [])
        name = f"{parent}.{key}" if parent else (key if isinstance(key, str) else repr(key))
        return f"{name}: unknown key; allowed here: {', '.join(keys)}"
    if kind == "missing":
        return f"{where}: required key is missing"
    if kind == "value_error":
        return f"{where}{e['ctx']['error']}"
    value = e.get("input")
    allowed = _allowed_phrase(kind, e.get("ctx") or {}, where, value, schema.allowed_keys)
    if where == "initial_state" and kind != "finite_number":
        allowed = _UNION_ALLOWED["initial_state"]
    return f"{where} = {_short_repr(value)}: {allowed}"


def pydantic_messages(err: ValidationError, root: type[BaseModel]) -> list[str]:
    """One line per problem of a study that fails the schema of ``root`` (:class:`pipeline.study.study.Study`)."""
    schema = Schema(root)
    return [_message(e, schema) for e in _picked_errors(err.errors(), schema)]
