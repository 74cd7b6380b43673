"""The gain table for users: every gain of :class:`quadctl.Gains` with its unit, default,
allowed range and meaning, read from the core's own table (``quadctl._core.gain_fields()``, the
rows that define the Rust ``Gains`` and that its ``validate`` checks).

``python3 -m quadctl.model.gain_table`` prints it as the Markdown table of docs/controllers.md
("Every gain"); ``tests/test_gain_table.py`` checks that the docs hold exactly this table.
"""

from __future__ import annotations

from .. import _core

__all__ = ["markdown", "format_default", "format_range"]

HEADER = "| gain | unit | default | range | meaning |\n|---|---|---|---|---|\n"


def _number(v: float) -> str:
    """``v`` as Python writes it, without a trailing ``.0`` (``544``, ``0.05``, ``46.64``):
    exact, so the text reads back as the same float."""
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def format_default(row: _core._GainField) -> str:
    """The default of a row of ``_core.gain_fields()`` as the docs write it."""
    default = row["default"]
    if row["kind"] == "numbers":
        assert isinstance(default, list)
        return "[" + ", ".join(_number(v) for v in default) + "]"
    if row["kind"] == "choice":
        return f"`{default}`"
    assert isinstance(default, (int, float))
    return _number(default)


def format_range(row: _core._GainField) -> str:
    """The range of a row as the docs write it: ``> 0``, ``>= 0``, ``finite``, ``[lo, hi]`` or
    ``[lo, hi)``, or the names of a choice (every number must also be finite)."""
    rule = row["range"]
    if rule == "positive":
        return "> 0"
    if rule == "non_negative":
        return ">= 0"
    if rule == "finite":
        return "finite"
    if rule == "within":
        assert row["lo"] is not None and row["hi"] is not None
        return f"[{_number(row['lo'])}, {_number(row['hi'])}{')' if row['hi_open'] else ']'}"
    return " or ".join(f"`{name}`" for name in row["choices"] or ())


def markdown() -> str:
    """The whole table, one row per gain in the order of the fields of ``Gains``."""
    rows = [
        f"| `{row['name']}` | {row['unit']} | {format_default(row)} | {format_range(row)} | {row['doc']} |\n"
        for row in _core.gain_fields()
    ]
    return HEADER + "".join(rows)


if __name__ == "__main__":
    print(markdown(), end="")
