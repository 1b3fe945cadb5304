"""The report on hostile input (issue #15, items 6-7): names from data cannot break report.md or
inject HTML; bench.md embeds only PNG files inside reports_dir; a re-run removes the figures it no
longer makes (and nothing else); report.max_html_bytes is not exceeded in silence; a user's file
named like a paper scenario does not stand in for it in the claims.

Figures are replaced by one tiny PNG where their pixels do not matter (the test stays fast).
"""

from __future__ import annotations

import json
import re

import pandas as pd
import pytest

from boostnet import artifact_io
from boostnet.errors import ConfigError
from boostnet.report import figures, output, stage
from boostnet.report.artifacts import load_artifacts
from boostnet.report.build import Report, build_report
from boostnet.report.claims import TOLERANCES, Context, evaluate_claims
from boostnet.report.view import EvalView, shipped_sha256

from .report_fixture import EXPERT, PLANT, write_fixtures
from .stagehelp import is_fifo, make_cfg, make_fifo

HOSTILE = "a|b<script>alert(1)</script>\r\nx`y*z*_w_ [l](javascript:alert(2)) \\ \x00\u2028end"
PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 16  # the signature is all local_png looks at
OPTS = {"dpi": 30, "decision_grid": 30}


@pytest.fixture(scope="module")
def arts(tmp_path_factory):
    return write_fixtures(tmp_path_factory.mktemp("artifacts"))


@pytest.fixture(scope="module")
def tiny_png():
    mp = pytest.MonkeyPatch()
    mp.setattr(figures, "png", lambda fig, dpi: PNG)
    yield
    mp.undo()


def _hostile(art):
    """The fixture with data strings replaced by HOSTILE: a PI controller (it reaches the claims), a
    further scenario, free text of the artifacts and config."""
    for df in (art.metrics, art.traces):
        df.loc[df["controller"] == "pi_paper", "controller"] = "pi_" + HOSTILE
    extra = art.metrics[art.metrics["scenario"] == "paper_normal"].copy()
    art.metrics = pd.concat([art.metrics, extra.assign(scenario=HOSTILE)], ignore_index=True)
    meta = art.evaluate_meta
    meta["scenarios"][HOSTILE] = dict(meta["scenarios"]["paper_normal"], name=HOSTILE)
    meta["diverged"]["pi_" + HOSTILE] = meta["diverged"].pop("pi_paper")
    art.simulate_meta["config"]["plant"]["name"] = HOSTILE
    art.simulate_meta["scenario"]["name"] = HOSTILE
    art.selected["rule"] = HOSTILE
    art.train["br"]["stop_reason"] = HOSTILE
    art.train["br"]["hidden_source"] = HOSTILE
    art.train["br"]["hidden"] = 7  # != selected: the artifact check prints hidden_source
    art.literal["scenario"] = HOSTILE
    return art


@pytest.fixture(scope="module")
def hostile(arts, tmp_path_factory, tiny_png):
    """One report of hostile artifacts, with a bench.md that references images in and out of
    reports_dir, rendered with report.max_html_bytes = 1."""
    base = tmp_path_factory.mktemp("hostile")
    reports = base / "reports"
    (reports / "figures").mkdir(parents=True)
    artifact_io.write_bytes(PNG + b"inside", reports / "figures" / "ok.png")
    artifact_io.write_bytes(b"GIF89a not a png", reports / "figures" / "fake.png")
    artifact_io.write_bytes(PNG + b"outside", base / "outside.png")
    (reports / "figures" / "link.png").symlink_to(base / "outside.png")
    (reports / "mpc_decision_cost_out.png").symlink_to(base / "outside.png")
    bench = (
        "# Benchmarks\n\n## Cost <b>bold</b>\n\n| case | ns |\n|---|---:|\n| `x<y` | 4 |\n\n"
        "![in](figures/ok.png) ![up](../outside.png) "
        f"![abs]({base / 'outside.png'}) ![link](figures/link.png) ![fake](figures/fake.png)\n\n"
        "<script>alert(3)</script> [j](javascript:alert(4))\n"
    )
    artifact_io.write_text(bench, reports / "bench.md")
    art = _hostile(load_artifacts(arts, reports, ("br", "mlp")))
    env = {"python": "3", HOSTILE: HOSTILE}
    rep = build_report(art, dict(OPTS, max_html_bytes=1), env, EXPERT, PLANT)
    return rep, reports, base


# ---------------------------------------------------------------------------------------------
# 1. names from data in report.md / report.html
# ---------------------------------------------------------------------------------------------
def _cells(line: str) -> list[str]:
    """A Markdown table row split on its unescaped pipes (a backslash escapes the next character)."""
    cells, cur, i = [], "", 0
    body = line.strip()[1:-1] if line.strip().endswith("|") else line.strip()[1:]
    while i < len(body):
        if body[i] == "\\" and i + 1 < len(body):
            cur += body[i : i + 2]
            i += 2
            continue
        if body[i] == "|":
            cells.append(cur)
            cur = ""
        else:
            cur += body[i]
        i += 1
    return cells + [cur]


def test_hostile_names_cannot_break_report_md(hostile):
    rep, _, _ = hostile
    md = rep.markdown
    assert "<" not in md and ">" not in md  # no tag of any kind: every < and > is an entity
    assert not re.search(r"[\x00-\x09\x0b-\x1f\x7f\u2028\u2029]", md)  # \n is the only control character
    assert not re.search(r"(?<!\\)\]\(javascript:", md)  # no link to a script: its brackets are escaped
    # the names are there, escaped, not dropped
    assert "pi_a\\|b&lt;script&gt;alert(1)&lt;/script&gt;" in md
    assert md.count("a\\|b&lt;script&gt;") >= 8  # claims, tables, prose, checks, environment
    tables, run = [], []
    for line in md.splitlines() + [""]:
        if line.startswith("|"):
            run.append(line)
        elif run:
            tables.append(run)
            run = []
    assert len(tables) >= 10
    for t in tables:
        n = len(_cells(t[0]))
        assert all(len(_cells(r)) == n for r in t), t[0]
    # the hostile controller has its row in the regulation table, its column in the legend, ...
    assert sum(HOSTILE[:1] in ln and "&lt;script" in ln for t in tables for ln in t) >= 4


def test_hostile_names_escaped_in_report_html(hostile):
    rep, _, _ = hostile
    html = rep.html
    assert "<script" not in html.lower() and "javascript:alert(2)" in html  # as text, not as a link
    assert "<b>" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "\r" not in html and "\x00" not in html
    assert all(a.startswith('<a href="#') for a in re.findall(r"<a\b[^>]*>", html))  # the contents only


def test_dollar_in_a_name_is_no_formula():
    """matplotlib reads $...$ as mathtext; a malformed one raised while the figure was drawn."""
    res = pd.DataFrame(
        {"model": ["m$\\frac{$"] * 2, "hidden": [2, 4], "seed": [0, 0], "val_accuracy": [0.9, 0.95]}
        | {"train_accuracy": [0.9, 0.95], "fit_time_s": [0.1, 0.2]}
    )
    out = figures.search_figure(res, {"hidden": 4, "rule": "$\\frac{$"}, 15, {"dpi": 20})
    assert out.startswith(b"\x89PNG") and figures.plain("a$b\n") == "a\\$b "


def test_md_code_and_md_text_round_trip():
    from boostnet.report.render import inline_html, inline_md, md_code, md_text

    assert md_code("paper_normal") == "`paper_normal`"
    assert md_code("a|b") == md_text("a|b") == "a\\|b"
    assert inline_html(md_text("*x* `y` a_b _c_")) == "*x* `y` a_b _c_"  # shown as itself
    assert inline_md("`a<b` **bold**") == "a&lt;b **bold**"  # no code span could hold the <


# ---------------------------------------------------------------------------------------------
# 2. bench.md images only from inside reports_dir
# ---------------------------------------------------------------------------------------------
def test_bench_images_only_from_inside_reports_dir(hostile):
    rep, _, base = hostile
    md, html = rep.markdown, rep.html
    assert "![in](figures/ok.png)" in md
    for alt, why in (
        ("up", "outside reports_dir"),
        ("abs", "outside reports_dir"),
        ("link", "outside reports_dir"),
        ("fake", "not a PNG file"),
    ):
        assert f"(image {alt}: " in md and f"(image {alt}: " in html, alt
        assert any(f"image {alt}:" in w and why in w for w in rep.warnings), (alt, rep.warnings)
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert "figures/ok.png" in refs and not any("outside" in r or "link" in r for r in refs)
    import base64

    assert base64.b64encode(PNG + b"inside").decode() in html
    assert base64.b64encode(PNG + b"outside").decode() not in html  # the file outside is never read in
    checks = md.split("## 9. Artifact checks")[1]
    assert "mpc_decision_cost_out.png left out of the benchmarks section: outside reports_dir" in checks
    assert checks.count("bench.md: (image ") == 4
    assert "Cost &lt;b&gt;bold&lt;/b&gt;" in md and "&lt;script&gt;alert(3)" in md


# ---------------------------------------------------------------------------------------------
# 3. stale figures
# ---------------------------------------------------------------------------------------------
def _rep(names):
    return Report("# r\n", "<html></html>\n", {n: PNG for n in names}, {"x": 1})


def test_rerun_removes_its_stale_figures_only(tmp_path):
    out, fig = tmp_path / "reports", tmp_path / "reports" / "figures"
    output.write_report(_rep(["a.png", "b.png", "c.png"]), out)
    artifact_io.write_bytes(PNG, fig / "mpc_decision_cost.png")  # bench's, never listed
    artifact_io.write_bytes(b"mine", fig / "notes.txt")
    artifact_io.write_bytes(PNG, tmp_path / "elsewhere.png")
    (fig / "c.png").unlink()
    (fig / "c.png").symlink_to(tmp_path / "elsewhere.png")  # listed, but now a link: left alone
    output.write_report(_rep(["a.png"]), out)
    assert sorted(p.name for p in fig.iterdir()) == [
        ".manifest.json",
        "a.png",
        "c.png",
        "mpc_decision_cost.png",
        "notes.txt",
    ]
    assert (tmp_path / "elsewhere.png").read_bytes() == PNG
    assert json.loads((fig / ".manifest.json").read_text()) == {"figures": ["a.png"]}


def test_tampered_manifest_removes_nothing_outside(tmp_path):
    out, fig = tmp_path / "reports", tmp_path / "reports" / "figures"
    output.write_report(_rep(["a.png"]), out)
    artifact_io.write_bytes(PNG, tmp_path / "victim.png")
    for names in (["../../victim.png", "../report.md", "/etc/hostname", ".manifest.json"], "a.png", {}):
        artifact_io.write_json({"figures": names}, fig / ".manifest.json")
        output.write_report(_rep(["a.png"]), out)
        assert (tmp_path / "victim.png").is_file() and (out / "report.md").is_file()
    artifact_io.write_text("not json", fig / ".manifest.json")
    output.write_report(_rep(["a.png"]), out)
    assert (fig / "a.png").is_file()


def test_failure_midway_keeps_what_the_old_report_shows(tmp_path, monkeypatch):
    out, fig = tmp_path / "reports", tmp_path / "reports" / "figures"
    output.write_report(_rep(["old.png"]), out)
    real = artifact_io.write_text

    def fail_on_md(text, path):
        if str(path).endswith("report.md"):
            raise OSError(28, "No space left on device")
        return real(text, path)

    monkeypatch.setattr(output.artifact_io, "write_text", fail_on_md)
    with pytest.raises(OSError):
        output.write_report(_rep(["new.png"]), out)
    assert (fig / "old.png").is_file()  # the old report.md still points at it
    assert json.loads((fig / ".manifest.json").read_text()) == {"figures": ["new.png", "old.png"]}
    monkeypatch.setattr(output.artifact_io, "write_text", real)
    output.write_report(_rep(["new.png"]), out)
    assert sorted(p.name for p in fig.glob("*.png")) == ["new.png"]


def test_stage_rerun_drops_figures_of_an_earlier_run(arts, tmp_path, tiny_png):
    out = tmp_path / "reports"
    fig = out / "figures"
    artifact_io.write_bytes(PNG, fig / "traces_my_old_scenario.png")  # made by an earlier report
    artifact_io.write_json({"figures": ["traces_my_old_scenario.png"]}, fig / ".manifest.json")
    artifact_io.write_bytes(PNG, fig / "traces_users_own.png")  # never listed: someone else's
    rep = stage.run(make_cfg(f"paths.data_dir={arts}", f"paths.reports_dir={out}", "++report.dpi=30"))
    have = {p.name for p in fig.glob("*.png")}
    assert have == set(rep.figures) | {"traces_users_own.png"}
    assert set(json.loads((fig / ".manifest.json").read_text())["figures"]) == set(rep.figures)
    refs = set(re.findall(r"\]\(figures/([^)]+)\)", (out / "report.md").read_text()))
    assert refs == set(rep.figures)


def test_figure_named_after_data_stays_in_figures(tmp_path):
    from boostnet.report.render import Fig

    assert Fig("general_traces_../../x<y>.png", PNG, "").name == "general_traces_.._.._x_y_.png"
    with pytest.raises(ValueError, match="plain PNG file names"):
        output.write_report(Report("", "", {"../x.png": PNG}, {}), tmp_path)


# ---------------------------------------------------------------------------------------------
# 4. report.max_html_bytes
# ---------------------------------------------------------------------------------------------
def test_max_html_bytes_exceeded_is_said(hostile, tmp_path, capsys):
    rep, _, _ = hostile
    size = len(rep.html.encode())
    line = (
        f"warning: report.max_html_bytes=1 exceeded: report.html is {size} bytes with the figures at 30 dpi; "
        "written anyway"
    )
    assert line in rep.warnings
    assert f"⚠ report.html is {size} bytes, over `report.max_html_bytes` = 1" in rep.markdown
    assert f"report.html is {size} bytes" in rep.html  # the stated size is the file's own
    output.write_report(rep, tmp_path)
    err = capsys.readouterr().err.splitlines()
    assert line in err and all(x.startswith("warning: ") for x in err)
    assert (tmp_path / "report.html").stat().st_size == size


def test_within_max_html_bytes_no_warning(arts, tmp_path, tiny_png):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    rep = build_report(art, OPTS, {"python": "3"}, EXPERT, PLANT)
    assert rep.warnings == [] and "max_html_bytes" not in rep.markdown


# ---------------------------------------------------------------------------------------------
# 5. claims only on the shipped scenarios
# ---------------------------------------------------------------------------------------------
SCENARIO_CLAIMS = (
    "settle",
    "disconnect",
    "reconnect",
    "reconnect_transient",
    "double",
    "offset",
    "pi_overshoot_pi_paper",
)


def _claims(art) -> dict:
    ev = EvalView(art.metrics, art.evaluate_meta)
    cx = Context(art=art, ev=ev, expert=EXPERT, plant=PLANT, tol=TOLERANCES)
    return {c.key: c for c in evaluate_claims(cx)}


def test_tampered_paper_normal_does_not_count(arts, tmp_path):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    assert _claims(art)["settle"].verdict == "not reproduced"  # the fixture: shipped, measured
    art.evaluate_meta["scenario_sha256"]["paper_normal"] = "f" * 64  # a user file named paper_normal
    c = _claims(art)
    assert c["settle"].verdict == "not measured"
    assert "paper_normal is not the shipped one (sha256 ffffffffffff…" in c["settle"].reason
    assert c["disconnect"].verdict == "reproduced"  # the other scenarios still count
    assert "left out: paper_normal is not the shipped one" in c["like_mpc"].reason
    assert "left out" in c["better_than_pi"].reason and "left out" in c["fsw"].reason


def test_scenario_claims_need_the_recorded_sha(arts, tmp_path):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    del art.evaluate_meta["scenario_sha256"]  # artifacts from before the field: strict
    c = _claims(art)
    for k in SCENARIO_CLAIMS + ("better_than_pi", "like_mpc", "fsw"):
        assert c[k].verdict == "not measured", k
    assert "records no scenario_sha256" in c["settle"].reason
    assert c["fsw"].reason.count("records no scenario_sha256") == 1  # said once, not per scenario
    assert c["accuracy"].verdict == "reproduced"  # claims on the data set are unaffected


def test_foreign_paper_scenario_not_shown_as_the_papers(arts, tmp_path, tiny_png):
    art = load_artifacts(arts, tmp_path, ("br", "mlp"))
    art.evaluate_meta["scenario_sha256"]["paper_load_double"] = "0" * 64
    md = build_report(art, OPTS, {"python": "3"}, EXPERT, PLANT).markdown
    assert "### paper_load_double (paper Fig. 9)" not in md and "### paper_normal (paper Fig. 7)" in md
    further = md.split("### Further scenarios")[1]
    assert "Not the paper's scenario: paper_load_double is not the shipped one" in further
    assert "*paper_load_double: metrics per segment" in further


def test_shipped_sha256_reads_only_shipped_files():
    assert shipped_sha256("paper_normal") and shipped_sha256("nope") is None
    for name in ("../../pyproject", "/etc/hostname", ".hidden", "", None, "a/b"):
        assert shipped_sha256(name) is None, name


def test_sweep_summary_escapes_override_values():
    """Override values and job names reach the sweep's markdown as text, never as markup."""
    import pandas as pd

    from boostnet.report.sweep import summary_markdown

    table = pd.DataFrame(
        {
            "stage": ["evaluate"],
            "controller": ["mpc"],
            "scenario": ["s"],
            "segment": [0],
            "metric": ["iae_vs"],
            "value": [1.0],
            "job": ["0"],
            "plant.c_f": ["<script>x</script>|"],
        }
    )
    info = {
        "jobs": ["0"],
        "swept": {"plant.c_f": ["<script>x</script>|", "b"]},
        "fixed": {"seed": "a|b"},
        "empty": ["j<1>"],
        "sweep_dir": "/tmp/s`w",
        "overrides": ["plant.c_f"],
    }
    md = summary_markdown(table, info, plot_name=None)
    import re

    assert re.search(r"(?<!\\)<", md) is None  # every "<" escaped: text, not a tag
    assert "a\\|b" in md and "a|b" not in md.replace("a\\|b", "")  # a "|" in a value cannot split a cell
    rows = [ln for ln in md.splitlines() if ln.startswith("|")]
    assert len({len(re.findall(r"(?<!\\)\|", ln)) for ln in rows}) == 1  # every row as wide as the header


def test_temporaries_of_a_killed_report_are_removed_and_others_kept(tmp_path):
    from boostnet.report.build import Report
    from boostnet.report.output import write_report

    out = tmp_path / "reports"
    (out / "figures").mkdir(parents=True)
    left = [out / ".report.md.abc123.tmp", out / "figures" / ".a.png.x_y1.tmp"]
    kept = [out / ".notes.txt.abc.tmp", out / "mine.tmp"]
    for p in left + kept:
        p.write_text("x")
    write_report(Report(markdown="# r\n", html="<p>r</p>", figures={}, metrics={}), out)
    assert not any(p.exists() for p in left) and all(p.exists() for p in kept)


def test_the_report_refuses_a_fifo_among_its_files_before_writing(tmp_path):
    from types import SimpleNamespace

    from boostnet.report.output import write_report

    p = make_fifo(tmp_path, "report.html")
    rep = SimpleNamespace(figures={}, markdown="m", html="h", metrics={}, claims=[], warnings=[])
    with pytest.raises(ConfigError, match="paths.reports_dir"):
        write_report(rep, tmp_path)
    assert is_fifo(p) and sorted(q.name for q in tmp_path.iterdir()) == ["report.html"]


_BENCH = {
    "decision_cost": {  # make bench's schema (a subset): the MPC is cheaper in C, ×0.055 side by side
        "hidden": 15,
        "ann_flops": 282,
        "mpc_flops": {"1": 29},
        "mpc_c_us": {"1": 0.012},
        "ann_by_hidden": {"15": {"c": 0.215}},
        "mpc_over_ann_time_ratio_at_N1": {"C -O2 scalar": {"median": 0.055, "unit": "x"}},
    }
}


def _report(d, out):
    from boostnet.report import stage

    from .test_report import _cfg

    rep = stage.run(_cfg(d, out))
    return {c.key: c for c in rep.claims}, (out / "report.md").read_text()


@pytest.fixture(scope="module")
def forged(tmp_path_factory):
    """The fixture's test accuracy set to the paper's 97.3 % while its confusion matrix says 100 %,
    the class counts of simulate/meta.json edited, both adopted (the import step); bench.json with the
    cost figures flipped by hand and its record recomputed (a forger can), the side-by-side ratio left."""
    import json

    from boostnet.report.provenance import write_vouched_json

    from .report_fixture import record_lineage, write_fixtures

    root = tmp_path_factory.mktemp("forged")
    d = write_fixtures(root / "data")
    p = d / "train" / "br" / "metrics.json"
    m = json.loads(p.read_text())
    (tn, fp), (fn, tp) = m["confusion_matrix"]
    m["confusion_matrix"], m["test_accuracy"] = [[tn + fp, 0], [0, fn + tp]], 0.973
    artifact_io.write_json(m, p)
    sm = json.loads((d / "simulate" / "meta.json").read_text())
    sm["rows_per_class"] = {"0": sm["rows"] - 100, "1": 100}
    artifact_io.write_json(sm, d / "simulate" / "meta.json")
    record_lineage(d, ("simulate", "train"))
    out = root / "reports"
    bench = json.loads(json.dumps(_BENCH))
    bench["decision_cost"]["mpc_c_us"] = {"1": 9.0}  # "cheaper" flag flipped; ×0.055 still beside it
    write_vouched_json(bench, out / "bench.json")
    return _report(d, out)


def test_an_edited_and_adopted_accuracy_does_not_flip_the_claim(forged):
    claims, _ = forged
    c = claims["accuracy"]
    assert c.verdict != "reproduced" and "confusion matrix" in c.reason, (c.verdict, c.reason)


def test_an_edited_class_balance_is_cross_checked_against_the_samples(forged):
    claims, _ = forged
    for key in ("class_balance", "dataset_rows"):
        assert claims[key].verdict == "not measured" and "samples.parquet" in claims[key].reason


def test_every_claim_resting_on_an_imported_stage_is_marked_and_the_report_lists_them(forged):
    claims, md = forged
    assert all("rests on imported" in c.reason and "(imported)" in c.measured for c in claims.values())
    assert "train is imported" in md and "simulate is imported" in md


def test_imported_stages_follow_the_upstream_records():
    from boostnet.report.provenance import imported_stages

    metas = {
        "simulate": {"imported": True, "upstream": {}},
        "split": {"upstream": {"simulate": "x"}},
        "search": {"upstream": {"split": "x"}},
        "evaluate": {"upstream": {}},
    }
    got = imported_stages(metas)
    assert got == {"simulate": ["simulate"], "split": ["simulate"], "search": ["simulate"], "evaluate": []}


def test_a_cost_flag_that_contradicts_its_own_ratio_flips_nothing(forged):
    claims, _ = forged
    c = claims["computation"]
    assert c.verdict == "not measured" and "disagrees with itself" in c.reason, (c.verdict, c.reason)


def test_an_edited_bench_json_is_left_out_of_the_report(tmp_path):
    import json

    from boostnet.report.provenance import write_vouched_json

    from .report_fixture import write_fixtures

    d = write_fixtures(tmp_path / "data")
    out = tmp_path / "reports"
    write_vouched_json(_BENCH, out / "bench.json")
    bench = json.loads((out / "bench.json").read_text())
    bench["decision_cost"]["mpc_c_us"] = {"1": 9.0}  # consistent with its ratio, but edited by hand
    bench["decision_cost"]["mpc_over_ann_time_ratio_at_N1"] = {"C -O2 scalar": {"median": 42.0}}
    artifact_io.write_json(bench, out / "bench.json")
    claims, md = _report(d, out)
    c = claims["computation"]
    assert c.verdict == "not measured" and "edited" in c.reason, c.reason
    assert "bench.json left out" in md


def test_a_bench_json_without_its_record_is_not_read(tmp_path):
    from boostnet.report.provenance import meta_path, read_vouched_json, write_vouched_json

    write_vouched_json(_BENCH, tmp_path / "bench.json")
    doc, sha, why = read_vouched_json(tmp_path / "bench.json")
    assert doc == _BENCH and sha and why is None
    meta_path(tmp_path / "bench.json").unlink()
    doc, sha, why = read_vouched_json(tmp_path / "bench.json")
    assert doc is None and "no bench.meta.json" in why
