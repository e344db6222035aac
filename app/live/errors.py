"""Errors of the live lab, each with the HTTP status it maps to. The API turns
them into responses; the CLI and the viewer show their message."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel, ValidationError


class LabError(Exception):
    status = 400

    def __init__(self, message: str, loc: Sequence[str | int] = ()) -> None:
        super().__init__(message)
        self.message = message
        self.loc = tuple(loc)


class Unauthorised(LabError):
    """A request that changes a session came without a token."""

    status = 401


class Forbidden(LabError):
    """A token was given, but it does not control this session."""

    status = 403


class NotFound(LabError):
    status = 404


class Conflict(LabError):
    status = 409


class Invalid(LabError):
    """A value that breaks a rule or a bound; ``loc`` names the field."""

    status = 422


class TooLarge(LabError):
    """A body or a custom preset above its size limit (the message names the limit)."""

    status = 413


class TooMany(LabError):
    """A count limit (sessions at once) is reached."""

    status = 429


def validate_params(params_cls: type[BaseModel], values: dict[str, Any], base: dict[str, Any] | None = None,
                    loc: Sequence[str] = ("body", "params")) -> BaseModel:
    """``base`` with ``values`` applied, validated; Invalid names the first bad field."""
    unknown = sorted(set(values) - set(params_cls.model_fields))
    if unknown:
        raise Invalid(f"unknown parameter {unknown[0]!r} (known: {', '.join(params_cls.model_fields)})",
                      (*loc, unknown[0]))
    try:
        return params_cls.model_validate({**(base or {}), **values})
    except ValidationError as e:
        err = e.errors()[0]
        raise Invalid(f"{'.'.join(map(str, err['loc']))}: {err['msg']}", (*loc, *err["loc"])) from None
