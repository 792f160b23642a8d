"""Random design files and random argument vectors thrown at the command line.

Whatever the input, a command ends with exit 0 and valid JSON on stdout, or with
exit 2 and exactly one line on stderr: never a traceback, never another status.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from leadscrew.cli import main
from leadscrew.params import PARAMETER_NAMES

#: Examples per test (150 by default; set LEADSCREW_RANDOM_EXAMPLES for a longer run).
EXAMPLES = int(os.environ.get("LEADSCREW_RANDOM_EXAMPLES", "150"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

NAMES = st.sampled_from([*PARAMETER_NAMES, "mass", "drive", "", "kc ", "Kc", "x.y"])
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**30, 10**30).map(str),
    st.sampled_from(["1e300", "-1e300", "1e-300", "0", "-0.0", "nan", "inf", "-inf", "1e5", "-1e5", "2e7",
                     "0.218", "5.57", "abc", "", "1_000", "0x10", "1e", "--1"]),
)


def _toml_value(depth: int = 0) -> st.SearchStrategy[str]:
    scalar = st.one_of(
        NUMBER_TEXT.filter(lambda t: t not in ("", "abc", "1e", "--1", "0x10", "1_000")),
        st.sampled_from(["true", "false", '"text"', "1979-05-27", "1979-05-27T07:32:00Z", "07:32:00",
                         "{}", "{a = 1}", "[]", "nan", "+inf", "0x10", "1_000", "'''x'''"]),
    )
    if depth >= 2:
        return scalar
    return st.one_of(scalar, st.lists(_toml_value(depth + 1), max_size=3).map(lambda v: f"[{', '.join(v)}]"))


@st.composite
def toml_documents(draw) -> str:
    """A TOML-ish document: keys at top level, in [drive], in other tables, or broken."""
    body = [f"{draw(NAMES)} = {draw(_toml_value())}" for _ in range(draw(st.integers(0, 5)))]
    layout = draw(st.sampled_from(["top", "drive", "mixed", "other", "broken", "deep"]))
    if layout == "drive":
        return "[drive]\n" + "\n".join(body) + "\n"
    if layout == "mixed":
        return "\n".join(body[:1]) + "\n[drive]\n" + "\n".join(body[1:]) + "\n"
    if layout == "other":
        return f"[{draw(st.sampled_from(['foo', 'drive.sub', 'params']))}]\n" + "\n".join(body) + "\n"
    if layout == "broken":
        return "\n".join(body) + draw(st.sampled_from(["\n= 3", "\n[drive\n", "\nm = ", "\x00\xff"]))
    if layout == "deep":
        n = draw(st.integers(100, 3000))
        return "m = " + "[" * n + "]" * n + "\n"
    return "\n".join(body) + "\n"


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def _check(argv: list[str]) -> None:
    code, out, err = _run(argv)
    event(f"exit {code}")
    assert "Traceback" not in err, (argv, err)
    assert code in (0, 2), (argv, code, err)
    if code == 0:
        json.loads(out)
    else:
        assert len(err.splitlines()) == 1 and err.startswith("leadscrew: error: "), (argv, err)


@SETTINGS
@given(doc=toml_documents(), model=st.sampled_from(["threads", "supports", "3dof"]),
       command=st.sampled_from(["info", "eig"]))
def test_random_design_files(doc, model, command):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "design.toml"
        path.write_text(doc, encoding="utf-8", errors="surrogateescape")
        _check([command, "--json", "--model", model, "--design", str(path)])


OPTION_VALUE = st.one_of(NUMBER_TEXT, st.sampled_from(["kc", "m", "mu", "R", "zz", "kc:1e5:1e7:5",
                                                        "kc:1e5:1e7:5:log", "kc:1e7:1e5:5", "m:1:2",
                                                        "kc:0:1e7:3:log", "mu:0:0.3:1000000000"]))


@st.composite
def argument_vectors(draw) -> list[str]:
    """An argument vector for a fast command: sensible options with random, often bad, values."""
    command = draw(st.sampled_from(["info", "eig", "loci", "intervals", "map", "export"]))
    argv = [command, "--json"]
    for _ in range(draw(st.integers(0, 3))):
        argv += ["--set", f"{draw(NAMES)}={draw(NUMBER_TEXT)}"]
    if draw(st.booleans()):
        argv += ["--model", draw(st.sampled_from(["threads", "supports", "3dof", "4dof", ""]))]
    if command in ("loci", "intervals"):
        argv += ["--param", draw(st.sampled_from(["kc", "m", "mu", "c", "R", "nope", "k1"]))]
        argv += ["--range", draw(NUMBER_TEXT), draw(NUMBER_TEXT)]
        argv += ["-n", draw(st.sampled_from(["2", "5", "1", "0", "-3", "1e9", "x", "1000000000000"]))]
        if draw(st.booleans()):
            argv.append("--log")
    if command == "map":
        argv += ["--x", draw(OPTION_VALUE), "--y", draw(OPTION_VALUE)]
        if draw(st.booleans()):
            argv += ["--workers", draw(st.sampled_from(["1", "0", "-1", "x"]))]
    if command == "export":
        name = draw(st.sampled_from(["x.json", "x.mat", "x", "x.txt", "nodir/x.json", ""]))
        argv += ["-o", "{tmp}/" + name]
    if draw(st.integers(0, 9)) == 0:  # now and then an option that does not exist or a stray word
        stray = draw(st.sampled_from(["--bogus", "-1e5", "extra", "--"]))
        argv.insert(draw(st.integers(1, len(argv))), stray)
    return argv


@SETTINGS
@given(argv=argument_vectors())
def test_random_argument_vectors(argv):
    with tempfile.TemporaryDirectory() as tmp:
        _check([a.replace("{tmp}", tmp) for a in argv])
