"""How one input of a campaign varies over its cases, parsed from its TOML value.

Forms:
- a bare value is fixed: `start_s = 10.0`;
- `{ list = [a, b, ...] }`: each case draws one entry, all equally likely;
- `{ uniform = [min, max] }` and `{ normal = [mean, sd] }`: each case draws a number;
- `{ grid = [a, b, ...] }` (the points listed) or `{ grid = [min, max], count = N }` (N evenly spaced points,
  both ends included): the cases walk the full factorial of every grid input (`cosim.campaign.cases`).

Kinds of value: `number` (finite), `snr` (dB: a number of at least `cosim.config.SNR_FLOOR_DB`, or inf / "inf"
for no noise), `name` (one of a set of
words), `seed` (a whole number in [0, 2^31): JSBSim keeps its seed in a C int). A bad value raises a
`SettingError` naming the input; the campaign loader adds the file.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Union

import numpy as np

from cosim.config import snr_problem
from cosim.errors import SettingError

SEED_LIMIT = 2**31
FORMS = ("list", "uniform", "normal", "grid")


@dataclass(frozen=True)
class Fixed:
    value: object


@dataclass(frozen=True)
class Choice:
    values: tuple


@dataclass(frozen=True)
class Uniform:
    low: float
    high: float


@dataclass(frozen=True)
class Normal:
    mean: float
    sd: float


@dataclass(frozen=True)
class Grid:
    values: tuple


Dispersion = Union[Fixed, Choice, Uniform, Normal, Grid]
RANDOM = (Choice, Uniform, Normal)


@dataclass(frozen=True)
class Kind:
    """What values an input takes: `kind` is number, snr, name or seed; `choices` for a name."""

    kind: str
    choices: tuple[str, ...] = ()

    def check(self, key: str, value) -> object:
        """`value` as the input's Python value (float, str or int), or a `SettingError` on `key`."""
        if self.kind == "name":
            if not isinstance(value, str) or value not in self.choices:
                raise SettingError(key, f"must be one of {', '.join(self.choices)}; got {value!r}")
            return value
        if self.kind == "seed":
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < SEED_LIMIT:
                raise SettingError(key, f"must be a whole number in [0, 2^31), got {value!r}")
            return value
        if self.kind == "snr" and isinstance(value, str) and value.strip().lower() in ("inf", "+inf"):
            return math.inf
        if self.kind == "snr" and snr_problem(value):
            raise SettingError(key, f"{snr_problem(value)}; got {value!r}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            raise SettingError(key, f"must be a number; got {value!r}")
        if self.kind == "number" and not math.isfinite(value):
            raise SettingError(key, f"must be a finite number, got {value!r}")
        return float(value)

    @property
    def numeric(self) -> bool:
        return self.kind in ("number", "snr")


def parse(key: str, raw, kind: Kind) -> Dispersion:
    """The dispersion written as `raw` (a TOML value) for the input `key`."""
    if not isinstance(raw, dict):
        return Fixed(kind.check(key, raw))
    forms = [name for name in raw if name in FORMS]
    extra = [name for name in raw if name not in (*FORMS, "count")]
    if extra:
        hint = difflib.get_close_matches(extra[0], FORMS, n=1)
        raise SettingError(f"{key}.{extra[0]}", "is not a dispersion form" +
                           (f" (did you mean {hint[0]!r}?)" if hint else f"; use one of {', '.join(FORMS)}"))
    if len(forms) != 1:
        raise SettingError(key, f"needs exactly one of {', '.join(FORMS)}; got {', '.join(raw) or 'an empty table'}")
    form = forms[0]
    if "count" in raw and form != "grid":
        raise SettingError(f"{key}.count", "only goes with grid")
    values = raw[form]
    if not isinstance(values, list) or not values:
        raise SettingError(f"{key}.{form}", f"must be a non-empty list, got {values!r}")
    if form == "grid":
        return _grid(key, values, raw.get("count"), kind)
    points = tuple(kind.check(f"{key}.{form}", v) for v in values)
    if form == "list":
        return Choice(points)
    if not kind.numeric or len(points) != 2:
        raise SettingError(f"{key}.{form}", f"takes two numbers [{'min, max' if form == 'uniform' else 'mean, sd'}]"
                                            f" of a numeric input; got {values!r}")
    a, b = points
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SettingError(f"{key}.{form}", f"needs finite numbers, got {values!r}")
    if form == "uniform":
        if a > b:
            raise SettingError(f"{key}.uniform", f"has min {a:g} > max {b:g}")
        return Uniform(a, b)
    if b < 0:
        raise SettingError(f"{key}.normal", f"has a negative standard deviation {b:g}")
    return Normal(a, b)


def _grid(key: str, values: list, count, kind: Kind) -> Grid:
    if count is None:
        return Grid(tuple(kind.check(f"{key}.grid", v) for v in values))
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise SettingError(f"{key}.count", f"must be a whole number >= 1, got {count!r}")
    if not kind.numeric or len(values) != 2:
        raise SettingError(f"{key}.grid", f"with a count takes [min, max] of a numeric input; got {values!r}")
    low, high = (kind.check(f"{key}.grid", v) for v in values)
    if low > high:
        raise SettingError(f"{key}.grid", f"has min {low:g} > max {high:g}")
    return Grid(tuple(np.linspace(low, high, count).tolist()))


def reach(dispersion: Dispersion) -> tuple:
    """The values that bound what `dispersion` gives: a fixed value, every point of a list or a grid, a
    uniform's ends, a normal's mean (its draws can fall anywhere, so they are checked case by case)."""
    if isinstance(dispersion, Fixed):
        return (dispersion.value,)
    if isinstance(dispersion, (Choice, Grid)):
        return dispersion.values
    if isinstance(dispersion, Uniform):
        return (dispersion.low, dispersion.high)
    return (dispersion.mean,)


def draw(dispersion: Dispersion, rng: np.random.Generator) -> object:
    """One case's value of a random dispersion (`Choice`, `Uniform`, `Normal`) from its own generator."""
    if isinstance(dispersion, Uniform):
        return float(rng.uniform(dispersion.low, dispersion.high))
    if isinstance(dispersion, Normal):
        return float(rng.normal(dispersion.mean, dispersion.sd))
    if isinstance(dispersion, Choice):
        return dispersion.values[int(rng.integers(len(dispersion.values)))]
    raise TypeError(f"{dispersion!r} is not random")
