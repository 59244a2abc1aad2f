"""attrs validators that name the field and the allowed range in their error message."""

import math

import attrs


def _real(value, self, field):
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{type(self).__name__}.{field.name} must be a real number, got {value!r}") from None


#: attrs converter to float whose error names the class and the field
to_float = attrs.Converter(_real, takes_self=True, takes_field=True)
#: the same, leaving None (a value not given) alone
to_optional_float = attrs.Converter(lambda value, self, field: None if value is None else _real(value, self, field),
                                    takes_self=True, takes_field=True)


def in_range(lo=-math.inf, hi=math.inf, *, lo_open=False, hi_open=False):
    """Validator: ``lo ≤ value ≤ hi`` (strict where ``*_open``); the value must be a finite real."""

    def check(inst, attribute, value):
        name = f"{type(inst).__name__}.{attribute.name}"
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be a real number, got {value!r}") from None
        if math.isnan(v) or (math.isinf(v) and not (math.isinf(lo) or math.isinf(hi))):
            raise ValueError(f"{name} = {value!r} is not a valid number")
        bad = (v < lo) or (v > hi) or (lo_open and v == lo) or (hi_open and v == hi)
        if bad:
            left = "<" if lo_open else "≤"
            right = "<" if hi_open else "≤"
            raise ValueError(f"{name} = {value!r} is out of range: "
                             f"allowed {lo:g} {left} {attribute.name} {right} {hi:g}")

    return check


def positive(inst, attribute, value):
    """Validator: a finite number > 0."""
    in_range(0.0, math.inf, lo_open=True, hi_open=True)(inst, attribute, value)


def non_negative(inst, attribute, value):
    """Validator: a finite number ≥ 0."""
    in_range(0.0, math.inf, hi_open=True)(inst, attribute, value)


def one_of(*choices):
    """Validator: the value is one of ``choices``."""

    def check(inst, attribute, value):
        if value not in choices:
            raise ValueError(
                f"{type(inst).__name__}.{attribute.name} = {value!r} is not allowed: "
                f"choose one of {', '.join(map(repr, choices))}"
            )

    return check
