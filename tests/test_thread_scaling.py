"""benchmarks/thread_scaling.py: arguments, and one tiny interleaved run end to end (fast).

No timing is asserted: the rates are whatever the machine gives; the test checks that every
round is measured for each of the three set-ups and that the ratios are the rates' ratios.
"""

import pytest

from helpers import load_benchmark

ts = load_benchmark("thread_scaling")


@pytest.mark.parametrize("argv", [["--sizes", "1e5,abc"], ["--rounds", "0"], ["--sizes", "nan"],
                                  ["--sizes", "10"], ["--steps", "0"]])
def test_bad_arguments_exit_2_naming_the_option(argv, capsys):
    assert ts.main(argv) == 2
    assert "--" in capsys.readouterr().err


def test_a_tiny_run_measures_every_round_and_writes_the_table(tmp_path):
    out = tmp_path / "scaling.md"
    assert ts.main(["--sizes", "2e3", "--rounds", "2", "--steps", "5", "--out", str(out)]) == 0
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| 2e+03 |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert int(cells[3]) == 2                       # rounds
    one, two, pair = (float(c) for c in cells[4:7])
    assert min(one, two, pair) > 0
    assert "- 2e+03: " in text and text.count("/") >= 4


def test_ratios_are_per_round_then_the_median():
    got = ts.summarize(one=[10.0, 10.0, 20.0], two=[15.0, 18.0, 30.0], pair=[20.0, 19.0, 40.0])
    # per round 1.5, 1.8, 1.5 (not 18 / 10 = 1.8, the ratio of the medians)
    assert got["median"]["speedup"] == pytest.approx(1.5)
    assert got["best"]["speedup"] == pytest.approx(1.8)
    assert got["median"]["ceiling"] == pytest.approx(2.0)
    assert got["median"]["two"] == 18.0 and got["best"]["pair"] == 40.0
    r = {"size": 1e5, "particles": 100, "steps": 5, "rounds": 3, "one": [10.0, 10.0, 20.0],
         "two": [15.0, 18.0, 30.0], "pair": [20.0, 19.0, 40.0], **got}
    text = ts.markdown([r], {"date": "d", "start": "s", "end": "e", "machine": "m",
                             "load_before": "0", "load_after": "0", "commit": "c",
                             "command": "x"})
    assert "| 1.50 (1.80) | 2.00 (2.00) |" in text
