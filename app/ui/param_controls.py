"""Which GUI control each behaviour parameter gets, read from its Params
field (type, bounds, default, description): nothing is declared twice."""

from __future__ import annotations

import enum
import typing
from dataclasses import dataclass
from typing import Any, Literal

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo


@dataclass(frozen=True)
class Control:
    name: str
    kind: Literal["slider", "number", "checkbox", "dropdown"]
    default: Any
    hint: str
    low: float | None = None
    high: float | None = None
    step: float | None = None
    options: tuple[str, ...] = ()
    integer: bool = False


def _bounds(info: FieldInfo) -> tuple[float | None, float | None, bool, bool]:
    """Lower and upper bound, and whether each is open (gt, lt)."""
    low = high = None
    open_low = open_high = False
    for m in info.metadata:
        if isinstance(m, at.Ge | at.Gt):
            open_low = isinstance(m, at.Gt)
            low = float(m.gt if isinstance(m, at.Gt) else m.ge)  # type: ignore[arg-type]
        elif isinstance(m, at.Le | at.Lt):
            open_high = isinstance(m, at.Lt)
            high = float(m.lt if isinstance(m, at.Lt) else m.le)  # type: ignore[arg-type]
    return low, high, open_low, open_high


def control_for(name: str, info: FieldInfo) -> Control:
    ann = info.annotation
    hint = info.description or name
    default = info.default
    if ann is bool:
        return Control(name, "checkbox", bool(default), hint)
    if typing.get_origin(ann) is Literal:
        opts = tuple(str(a) for a in typing.get_args(ann))
        return Control(name, "dropdown", str(default), hint, options=opts)
    if isinstance(ann, type) and issubclass(ann, enum.Enum):
        return Control(name, "dropdown", str(default.value), hint, options=tuple(str(e.value) for e in ann))
    low, high, open_low, open_high = _bounds(info)
    integer = ann is int
    if low is not None and high is not None:
        span = high - low
        if integer and span <= 1000:
            return Control(name, "slider", int(default), hint, int(low) + open_low, int(high) - open_high, 1,
                           integer=True)
        # a slider only where its steps can hold the default (p_leave = 1e-4 on [0, 1] gets a number box);
        # an open bound is pulled in by one step so the slider never offers a refused value
        step = span / 200
        if not integer and (default == 0 or abs(default) >= span / 100):
            lo_f, hi_f = low + step * open_low, high - step * open_high
            if lo_f <= default <= hi_f:
                return Control(name, "slider", float(default), hint, lo_f, hi_f, step)
    # a number box shows the bounds; a value on an open bound is refused by the server, naming the field
    step = 1 if integer else (abs(default) / 10 if default else 0.01)
    return Control(name, "number", default, hint, low, high, step, integer=integer)


def controls(params_cls: type[BaseModel]) -> list[Control]:
    return [control_for(n, f) for n, f in params_cls.model_fields.items()]


def coerce(control: Control, value: Any) -> Any:
    """A GUI value back to the parameter's type."""
    if control.kind == "checkbox":
        return bool(value)
    if control.kind == "dropdown":
        return value
    return round(value) if control.integer else float(value)
