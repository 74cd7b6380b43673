"""The one gain table (``GAIN_FIELDS`` of the Rust core, ``_core.gain_fields()`` here) against
everything else that names the gains: the ``Gains`` dataclass field by field (names, order,
types, defaults bit for bit, docs, and each range, by the verdict on values just inside and
just outside it), the bindings' dicts both ways, and the docs' tables."""

from __future__ import annotations

import ast
import math
import re
import struct
from dataclasses import fields
from pathlib import Path

import pytest

import quadctl
from quadctl import _core
from quadctl.errors import ParameterError
from quadctl.model import gain_table
from quadctl.model.config import gains_config, params_config
from quadctl.model.params import Gains

ROWS = _core.gain_fields()
BY_NAME = {row["name"]: row for row in ROWS}
DOCS = Path(__file__).resolve().parent.parent / "docs"
TINY = 5e-324  # the smallest positive float


def _bits(v: float) -> bytes:
    return struct.pack("<d", v)


def _kind_of_annotation(annotation: object) -> str:
    return {"float": "number", "tuple[float, ...]": "numbers", "str": "choice"}[str(annotation)]


def test_the_table_has_every_gain_once_with_unit_doc_and_a_known_range():
    names = [row["name"] for row in ROWS]
    assert len(names) == 33 and len(set(names)) == 33
    for row in ROWS:
        assert row["field"] == f"gains.{row['name']}"
        assert row["unit"] and row["doc"], row["name"]
        assert row["range"] in ("positive", "non_negative", "finite", "within", "one_of")
        assert (row["range"] == "within") == (row["lo"] is not None) == (row["hi_open"] is not None)
        assert (row["range"] == "one_of") == (row["kind"] == "choice") == (row["choices"] is not None)
        assert (row["kind"] == "numbers") == (row["length"] is not None)
    assert BY_NAME["network_inputs"]["choices"] == list(_core.NETWORK_INPUTS)


def test_the_dataclass_has_the_tables_fields_in_its_order_with_its_kinds():
    assert [f.name for f in fields(Gains)] == [row["name"] for row in ROWS]
    for f in fields(Gains):
        assert _kind_of_annotation(f.type) == BY_NAME[f.name]["kind"], f.name


def test_the_dataclass_defaults_are_the_tables_bit_for_bit():
    g = Gains()
    for row in ROWS:
        value, default = getattr(g, row["name"]), row["default"]
        if row["kind"] == "number":
            assert isinstance(value, float) and _bits(value) == _bits(default), row["name"]
        elif row["kind"] == "numbers":
            assert isinstance(value, tuple) and len(value) == row["length"] == len(default)
            assert [_bits(v) for v in value] == [_bits(v) for v in default], row["name"]
        else:
            assert value == default, row["name"]
    # The dict the core writes is the one the dataclass makes, key for key in the same order.
    core = _core.default_gains()
    assert list(core) == [row["name"] for row in ROWS]
    assert core == gains_config(g)


def _field_docstrings() -> dict[str, str]:
    """The docstring written under each field of ``class Gains`` in params.py."""
    tree = ast.parse(Path(quadctl.model.params.__file__).read_text())
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Gains"]
    docs = {}
    for stmt, after in zip(cls.body, cls.body[1:], strict=False):
        if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
            assert isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant), stmt.target.id
            docs[stmt.target.id] = after.value.value
    return docs


def test_every_field_of_the_dataclass_is_documented_as_in_the_table():
    """What a user reads on hovering a field is the core's doc and unit."""
    docs = _field_docstrings()
    assert list(docs) == [row["name"] for row in ROWS]
    for row in ROWS:
        assert docs[row["name"]] == f"{row['doc']} [{row['unit']}]"


def _edges(row) -> tuple[list[object], list[object]]:
    """Values just outside and just inside the range of ``row``."""
    nonfinite = [math.nan, math.inf, -math.inf]
    rule = row["range"]
    if rule == "positive":
        return [*nonfinite, 0.0, -0.0, -TINY], [TINY, 1e300]
    if rule == "non_negative":
        return [*nonfinite, -TINY], [0.0, -0.0, 1e300]
    if rule == "finite":
        return nonfinite, [-1e308, 0.0, 1e308]
    if rule == "within":
        lo, hi = row["lo"], row["hi"]
        top = math.nextafter(hi, -math.inf) if row["hi_open"] else hi
        return [*nonfinite, math.nextafter(lo, -math.inf), math.nextafter(top, math.inf)], [lo, top]
    return ["raw", "", "Paper"], list(row["choices"])


def _with(row, v: object) -> object:
    """The value of field ``row`` holding ``v`` (one of the values, for a vector gain)."""
    if row["kind"] == "numbers":
        values = list(row["default"])
        values[3] = v
        return tuple(values)
    return v


def _verdicts(row, v: object) -> tuple[str | None, str | None]:
    """The errors (``None``: accepted) of ``Gains(name=v)`` and of the core given a gains dict
    with ``v``, as ``"field: message"``."""
    name, value = row["name"], _with(row, v)
    try:
        Gains(**{name: value})
        ours = None
    except ParameterError as exc:
        ours = f"{exc.field}: {exc}"
    config = gains_config(Gains())
    config[name] = list(value) if isinstance(value, tuple) else value
    try:
        _core.validate_gains(config)
        core = None
    except ParameterError as exc:
        core = f"{exc.field}: {exc}"
    return ours, core


@pytest.mark.parametrize("name", [row["name"] for row in ROWS])
def test_the_dataclass_and_the_core_agree_on_each_range(name):
    """Just outside the range: both refuse, naming the field, with the core's words; just
    inside: both accept. The dataclass has no range rule of its own to disagree with."""
    row = BY_NAME[name]
    outside, inside = _edges(row)
    for v in outside:
        ours, core = _verdicts(row, v)
        assert ours is not None and core is not None, (name, v)
        assert core.startswith(f"gains.{name}: gains.{name} must be ")
        assert ours == core.replace(f"gains.{name}", f"Gains.{name}"), (name, v)
        if row["kind"] != "choice":
            assert f" must be {row['allowed']}, got " in core
    for v in inside:
        assert _verdicts(row, v) == (None, None), (name, v)


def test_a_scenario_override_meets_the_same_rules():
    s = quadctl.scenario("paper-4.1")
    for row in ROWS:
        outside, _ = _edges(row)
        with pytest.raises(ParameterError, match=rf"Gains\.{row['name']} must be"):
            s.replace(gains={row["name"]: _with(row, outside[0])})


def test_the_dataclass_checks_types_and_shapes_by_the_kinds_of_the_table():
    with pytest.raises(ParameterError, match=r"Gains\.kv must be a real number, got str"):
        Gains(kv="fast")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"Gains\.accel_ff must be a real number, got bool"):
        Gains(accel_ff=True)
    with pytest.raises(ParameterError, match=r"Gains\.centers must have 7, 15, 31 or 63 values"):
        Gains(centers=(0.0,) * 6)
    with pytest.raises(ParameterError, match=r"Gains\.centers must be a sequence of numbers"):
        Gains(centers=1.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"Gains\.network_inputs must be one of 'paper', 'errors', got 1"):
        Gains(network_inputs=1)  # type: ignore[arg-type]
    assert Gains(kv=12, centers=range(7)).centers == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def test_the_core_reads_a_gains_dict_by_the_table():
    good = gains_config(Gains(kv=12.0, centers=(-3, -2, -1, 0, 1, 2, 3), network_inputs="errors"))
    _core.validate_gains(good)
    # A key that is not a gain is refused, naming it (the gains are listed).
    with pytest.raises(ParameterError, match=r"gains\.kp is not a gain; the gains are lam, kv, adapt") as err:
        _core.validate_gains({**good, "kp": 1.0})
    assert err.value.field == "gains.kp"
    with pytest.raises(ParameterError, match=r"gains\.3 is not a gain"):
        _core.validate_gains({**good, 3: 1.0})
    # Every gain must be there.
    for row in ROWS:
        partial = {k: v for k, v in good.items() if k != row["name"]}
        with pytest.raises(ParameterError, match=rf"^gains\.{row['name']} is missing$"):
            _core.validate_gains(partial)
    with pytest.raises(ParameterError, match=r"gains\.kv has the wrong type \(str\)"):
        _core.validate_gains({**good, "kv": "x"})
    with pytest.raises(ParameterError, match=r"gains\.centers must have 7, 15, 31 or 63 values"):
        _core.validate_gains({**good, "centers": [1.0, 2.0]})
    with pytest.raises(ParameterError, match=r"gains\.centers must be a sequence of numbers"):
        _core.validate_gains({**good, "centers": "abcdefg"})
    # What the core read is what it flies: the same flight from the dataclass and from a dict
    # with numpy centers.
    np = pytest.importorskip("numpy")
    s = quadctl.scenario("paper-4.1").replace(duration=1.0, disturbances=quadctl.Disturbances(), gains={"kv": 12.0})
    from quadctl.model.config import flight_config

    config = gains_config(s.gains)
    a = _core.simulate(flight_config(s), config, "rbfnn-intsmc", 1)
    b = _core.simulate(flight_config(s), {**config, "centers": np.array(config["centers"])}, "rbfnn-intsmc", 1)
    assert np.array_equal(a["state"], b["state"])


def test_the_gain_rule_writes_every_gain_of_the_table():
    """The dict the core writes for a vehicle has the table's keys, reads back unchanged."""
    v = quadctl.vehicle("crazyflie")
    act = None if v.actuators is None else v.actuators.as_dict()
    raw = _core.vehicle_gains("rbfnn-intsmc", params_config(v.params), act, 500.0)
    assert list(raw) == [row["name"] for row in ROWS]
    g = Gains(**raw)
    assert g.network_inputs == "errors" and g.accel_ff == 1.0 and g.tilt_max > 0
    back = gains_config(g)
    assert back == raw and all(_bits(back[k]) == _bits(raw[k]) for k in raw if isinstance(raw[k], float))


# The docs.


def _docs_gain_table() -> list[list[str]]:
    text = (DOCS / "controllers.md").read_text()
    section = text.split("\n## Every gain\n", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("| `")]
    return [[cell.strip() for cell in ln.strip("|").split(" | ")] for ln in lines]


def _parse_default(text: str) -> object:
    if text.startswith("`"):
        return text.strip("`")
    if text.startswith("["):
        return [float(v) for v in text.strip("[]").split(", ")]
    return float(text)


def _parse_range(text: str) -> tuple:
    if text == "> 0":
        return ("positive",)
    if text == ">= 0":
        return ("non_negative",)
    if text == "finite":
        return ("finite",)
    m = re.fullmatch(r"\[(\S+), (\S+)([\])])", text)
    if m:
        return ("within", float(m[1]), float(m[2]), m[3] == ")")
    return ("one_of", re.findall(r"`([^`]+)`", text))


def _row_range(row) -> tuple:
    if row["range"] == "within":
        return ("within", row["lo"], row["hi"], row["hi_open"])
    if row["range"] == "one_of":
        return ("one_of", row["choices"])
    return (row["range"],)


def test_the_docs_gain_table_is_the_one_the_command_prints():
    assert gain_table.markdown() in (DOCS / "controllers.md").read_text()


def test_the_docs_gain_table_says_what_the_core_does_row_by_row():
    docs = _docs_gain_table()
    assert [cells[0] for cells in docs] == [f"`{row['name']}`" for row in ROWS]
    for cells, row in zip(docs, ROWS, strict=True):
        name, unit, default, rng, doc = cells
        assert unit == row["unit"], name
        parsed = _parse_default(default)
        if row["kind"] == "number":
            assert _bits(parsed) == _bits(row["default"]), name  # type: ignore[arg-type]
        else:
            assert parsed == row["default"], name
        assert _parse_range(rng) == _row_range(row), name
        assert doc == row["doc"], name


def _named_values(cells: str) -> list[str]:
    """The comma-separated values of a defaults cell (``100, 5, 500``), brackets kept whole."""
    return [v.strip() for v in re.split(r",\s*(?![^\[]*\])", cells.strip())]


def _leading_number(text: str) -> float | list[float]:
    text = text.strip("`")
    if text.startswith("["):
        return [float(v) for v in text.strip("[]").split(",")]
    return float(re.match(r"-?[\d.e+-]+", text)[0])  # type: ignore[index]


def test_the_other_defaults_in_the_docs_are_the_tables():
    """docs/algorithm.md's gain tables (sections 9 and 12) and docs/scenarios.md's `[gains]`
    row name defaults too: every one of them is the table's."""
    checked = set()
    for line in (DOCS / "algorithm.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("| `") or len(cells) < 2:
            continue
        names = re.findall(r"`([^`]+)`", cells[0])
        if not all(n in BY_NAME for n in names):
            continue
        values = _named_values(cells[1]) if len(names) > 1 else [cells[1]]
        assert len(values) == len(names), line
        for n, v in zip(names, values, strict=True):
            assert _leading_number(v) == BY_NAME[n]["default"], (n, v)
            checked.add(n)
    assert {"lam", "kv", "centers", "a_n", "filter_zeta", "se3_kp_z", "se3_kw"} <= checked
    row = next(ln for ln in (DOCS / "scenarios.md").read_text().splitlines() if ln.startswith("| `[gains]` | `lam`"))
    named = re.findall(r"`(\w+)`(?: \(([^)]*)\))?", row)
    mentioned = [n for n, _ in named if n in BY_NAME]
    assert sorted(mentioned) == sorted(BY_NAME), "every gain once"
    for n, v in named:
        if n in BY_NAME and v and re.match(r"`?[\[\d-]", v):
            assert _leading_number(v) == BY_NAME[n]["default"], (n, v)
            checked.add(n)
    assert len(checked) >= 27
