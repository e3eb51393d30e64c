"""The validation sweep reuses a finished run only if it ran the same case."""
import json

from comparisons.validation import run_sweep


def test_a_cached_run_is_reused_only_for_the_same_case(tmp_path):
    first = run_sweep(tmp_path, (8,), 1, aspects=(0.55,))[0]
    again = run_sweep(tmp_path, (8,), 2, aspects=(0.55,))[0]        # threads do not matter
    assert again["wall_s"] == first["wall_s"]                        # read back, not rerun
    run_json = next(tmp_path.glob("runs/*/run.json"))
    record = json.loads(run_json.read_text())
    record["case"]["solver"]["flip"] = 1.0                          # as if made under old defaults
    run_json.write_text(json.dumps(record))
    redone = run_sweep(tmp_path, (8,), 1, aspects=(0.55,))[0]
    assert json.loads(run_json.read_text())["case"]["solver"]["flip"] is None
    assert redone["runout"] == first["runout"]
