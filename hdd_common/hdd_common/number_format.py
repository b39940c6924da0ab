"""How every report writes a number: one formatter, one spelling for a missing value and one for NaN.

    format_number(0.012345)                    -> '0.01235'
    format_number(1234.5, 3, plain_from=1000)  -> '1234'      (no decimals from 1000 up)
    format_number(0.5, 3, fixed=True)          -> '0.500'
    format_number(float("nan"))                -> 'n/a'       (NOT_A_NUMBER)
    format_number(None)                        -> '-'         (ABSENT)

A NaN is a value that does not exist (a settling time of a run that never settles, a metric of a diverged run);
None is a cell with nothing to show. A report that means something more specific by NaN ("never settles") says so
in its own words, before it calls this.
"""
from __future__ import annotations

import math
import numbers

ABSENT = "-"
"""A cell with no value: not measured, not applicable."""
NOT_A_NUMBER = "n/a"
"""A NaN."""


def format_number(value: object, digits: int = 4, *, fixed: bool = False, plain_from: float | None = None,
                  thousands: bool = False, unit: str = "") -> str:
    """``value`` as text for a table.

    A float gets ``digits`` significant digits ('g'), or ``digits`` decimals with ``fixed``; from ``plain_from`` up
    (in size) it is written without decimals. ``thousands`` groups the digits of a large number ('12,345'). An
    integer is written whole. ±inf is 'inf' / '-inf', NaN :data:`NOT_A_NUMBER`, None :data:`ABSENT`; a list or
    tuple is its items joined by '-'; anything else is ``str(value)``. ``unit`` follows a number (not 'n/a' or '-').
    """
    if value is None:
        return ABSENT
    if isinstance(value, (list, tuple)):
        return "-".join(format_number(v, digits, fixed=fixed, plain_from=plain_from, thousands=thousands, unit=unit)
                        for v in value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return str(value)
    if isinstance(value, numbers.Integral):
        return f"{int(value):,}{unit}" if thousands else f"{int(value)}{unit}"
    x = float(value)
    if math.isnan(x):
        return NOT_A_NUMBER
    if math.isinf(x):
        return ("inf" if x > 0 else "-inf") + unit
    if plain_from is not None and abs(x) >= plain_from:
        return (f"{x:,.0f}" if thousands else f"{x:.0f}") + unit
    return (f"{x:.{digits}f}" if fixed else f"{x:.{digits}g}") + unit
