"""Figures, the report page and the `report` subcommand on a hand-built results folder."""

from __future__ import annotations

import re

import pandas as pd
import pytest
import yaml

from assemblybench.cli import main
from assemblybench.report import figures
from assemblybench.report.names import FIGURES, TABLES
from test_report_fixtures import full_metrics, metrics_frame, write_results


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return write_results(tmp_path_factory.mktemp("report") / "results")


def _run(argv):
    return main(["report", *argv])


def _assert_written(paths):
    assert {p.suffix for p in paths} == {".png", ".pdf"}
    for p in paths:
        assert p.exists() and p.stat().st_size > 1000, p


def test_steps_figure_names_the_level_of_its_bands(monkeypatch, tmp_path):
    titles = []

    def keep_title(fig, path):
        titles.append(fig.get_suptitle())
        figures.plt.close(fig)
        return []

    monkeypatch.setattr(figures, "save", keep_title)
    metrics = {("assemblydyno", "gt_order"): full_metrics("assemblydyno", "gt_order", 1.0)}
    figures.plot_steps(metrics, tmp_path / "steps.png", level=0.9)
    figures.plot_steps(metrics, tmp_path / "steps.png")
    assert titles == ["Performance as a function of the number of steps (bands: 90 % CI)",
                      "Performance as a function of the number of steps (bands: 95 % CI)"]


@pytest.mark.slow
def test_figure_builders(tmp_path):
    metrics = {(v, s): full_metrics(v, s, b) for v, b in (("assemblydyno", 1.0), ("manualpa", -5.0)) for s in ("standard", "gt_order")}
    _assert_written(figures.plot_steps(metrics, tmp_path / "steps.png", bin_edges=[2, 3, 4, 5, 6, 8, 10]))
    _assert_written(figures.plot_translation_error(metrics, tmp_path / "err.png"))
    _assert_written(figures.plot_approach(metrics, tmp_path / "approach.png"))  # fixture has no approach rows: "not run"
    _assert_written(figures.plot_steps({}, tmp_path / "steps_empty.png"))  # nothing run: "not run" panels, no crash
    _assert_written(figures.plot_text_effect(None, tmp_path / "text.png"))
    _assert_written(figures.plot_friction(pd.DataFrame({"metric": ["stuck_share"], "value": [0.2]}), tmp_path / "friction.png"))
    wide = pd.DataFrame({"epoch": [0, 1, 2], "loss": [3.0, 2.0, 1.5], "val_loss": [3.5, 2.5, 2.0]})
    _assert_written(figures.plot_training_curves({"wide": wide}, tmp_path / "curves.png"))


@pytest.mark.slow
def test_report_stage_writes_every_table_figure_and_page(results):
    extra = results / "extra"
    assert _run(["--results", str(results), "--variants", str(results / "no_variants.tsv"),
                 "--friction", str(extra / "friction.parquet"), "--postprocess", str(extra / "postprocess.parquet"),
                 "--classical", str(extra / "classical.parquet"),
                 "--training-curves", str(results / "variants" / "assemblydyno" / "trajectory_curve.parquet"),
                 "--config", '{"sim": {"gravity": 0.0, "substeps": 60}, "metrics": {"step_bin_edges": [2, 3, 4, 5, 6, 8, 10]}}']) == 0
    for stem in TABLES:
        for ext in ("md", "csv", "tex"):
            assert (results / "tables" / f"{stem}.{ext}").exists(), (stem, ext)
    for stem in FIGURES:
        for ext in ("png", "pdf"):
            assert (results / "figures" / f"{stem}.{ext}").exists(), (stem, ext)
    main = pd.read_csv(results / "tables" / "main.csv", dtype=str)
    row = main[(main.Model == "AssemblyDyno") & (main.Setting == "Standard setting")].iloc[0]
    assert row["PA (%)"] == "71.00 (71.21)"
    assert main[main.Model == "w/o trajectory"]["PA (%)"].str.startswith("not run").all()
    assert "| Setting | Model | KD |" in (results / "tables" / "main.md").read_text()
    assert r"\toprule" in (results / "tables" / "main.tex").read_text()
    sanity = (results / "tables" / "simulator_sanity.md").read_text()
    assert "95.00" in sanity and "stuck_share_default_friction (%) | 25.00" in sanity

    html = (results / "report" / "index.html").read_text()
    for stem, (title, _) in TABLES.items():
        assert re.search(re.escape(title.replace("&", "&amp;")), html), title
    for stem, (title, _) in FIGURES.items():
        assert f"Figure: {title}" in html
    assert html.count("data:image/png;base64,") == len(FIGURES)  # no dataset_stats figure in this folder
    assert html.count("<table") == len(TABLES)
    assert 'href="../manuals/pages/asm_a.html"' in html  # relative to report/
    assert "71.00 (71.21)" in html


def test_report_page_refuses_missing_tables(tmp_path):
    with pytest.raises(FileNotFoundError, match="report --only tables"):
        _run(["--results", str(tmp_path), "--only", "page"])


def _cli_has_report() -> bool:
    from assemblybench.cli import build_parser

    return "report" in build_parser()._subparsers._group_actions[0].choices


@pytest.mark.slow
def test_report_rules_build_the_page_with_snakemake(tmp_path):
    """report_tables, report_figures and report_page run on a hand-built results folder."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    results = write_results(tmp_path / "results" / "default")
    (tmp_path / "config").mkdir()
    variants_file = yaml.safe_load((repo / "config" / "config.yaml").read_text())["variants"]  # the default's table
    shutil.copy(repo / variants_file, tmp_path / variants_file)
    names = pd.read_csv(tmp_path / variants_file, sep="\t").name
    for variant in names:  # every variant "run": copies of the wo_text tables under its name
        for setting in ("standard", "gt_order"):
            path = results / "metrics" / variant / f"{setting}.parquet"
            if not path.exists():
                frame = pd.read_parquet(results / "metrics" / "wo_text" / f"{setting}.parquet").assign(variant=variant)
                from assemblybench.io import schema

                schema.write_table(frame, path, schema.METRICS)
        curve = results / "variants" / variant / "trajectory_curve.parquet"
        if not curve.exists():
            curve.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(results / "variants" / "assemblydyno" / "trajectory_curve.parquet", curve)
    shutil.copy(results / "metrics" / "text_effect" / "assemblydyno_vs_wo_text_gt_order.parquet",
                results / "metrics" / "text_effect" / "assemblydyno_vs_wo_text_standard.parquet")
    # the experiments' tables where the workflow names them (their rules are not included here)
    for name, path in {"friction": "tables/friction.parquet", "postprocess": "tables/postprocess.parquet",
                       "classical": "classical/success.parquet"}.items():
        (results / path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(results / "extra" / f"{name}.parquet", results / path)
    # the order models' curves and the qualitative variant's rollouts, which the figures read
    from assemblybench.io import schema
    from assemblybench.models.config import load_variant

    for variant in names:
        curve = results / "order" / load_variant(tmp_path / variants_file, variant).order_key / "order_curve.parquet"
        curve.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(results / "variants" / "assemblydyno" / "trajectory_curve.parquet", curve)
    predictions = pd.read_parquet(results / "variants" / "assemblydyno" / "predictions.parquet")
    rollouts = predictions[predictions.setting == "gt_order"].assign(contact=False, blown_up=False)
    schema.write_table(rollouts, results / "variants" / "assemblydyno" / "rollouts_gt_order.parquet", schema.ROLLOUTS)
    snakefile = tmp_path / "Snakefile"
    rules = repo / "workflow" / "rules"
    # report_page links the viewer pages (rules/viewer.smk, which reads the manuals' tables)
    snakefile.write_text(f'configfile: "{repo / "config" / "config.yaml"}"\n' + "".join(
        f'include: "{rules / name}.smk"\n' for name in ("common", "dataset", "manuals", "viewer", "report")))
    bin_dir = Path(sys.executable).parent
    path = f"{bin_dir}:{os.environ.get('PATH', '')}"
    if not _cli_has_report():  # until cli.py lists the stage, a shim that adds it
        shim = tmp_path / "bin" / "assemblybench"
        shim.parent.mkdir()
        shim.write_text(f"#!{sys.executable}\nimport sys\nfrom assemblybench import cli\n"
                        "cli.STAGE_MODULES.append('assemblybench.stages.report')\nsys.exit(cli.main())\n")
        shim.chmod(0o755)
        path = f"{shim.parent}:{path}"
    env = {**os.environ, "PATH": path}
    run = subprocess.run([str(bin_dir / "snakemake"), "--snakefile", str(snakefile), "-d", str(tmp_path), "--cores", "1",
                          "results/default/report/index.html"], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    html = (results / "report" / "index.html").read_text()
    assert "Dataset statistics" in html and html.count("data:image/png;base64,") == len(FIGURES) + 1
    for stem in TABLES:
        assert (tmp_path / "logs" / "default" / "report" / "tables.log").exists()
        assert (results / "tables" / f"{stem}.tex").exists()


def test_page_has_every_table_and_figure(tmp_path):
    """write_report_page on hand-written table CSVs and tiny PNGs: every section, embedded images, relative links."""
    from PIL import Image

    from assemblybench.report.build import write_report_page

    tables, figs, manuals = tmp_path / "tables", tmp_path / "figures", tmp_path / "manuals"
    for d in (tables, figs, manuals / "pages"):
        d.mkdir(parents=True)
    for i, stem in enumerate(TABLES):
        pd.DataFrame({"Model": [f"model {i} & co"], "PA (%)": [f"{i}.00 (79.69)"]}).to_csv(tables / f"{stem}.csv", index=False)
    for stem in FIGURES:
        Image.new("RGB", (4, 4), "red").save(figs / f"{stem}.png")
    for aid in ("b", "a", "c"):
        (manuals / "pages" / f"{aid}.html").write_text(aid)
    page = write_report_page(tables, figs, tmp_path / "report" / "index.html", manuals, preferred_manuals=["c"], n_manuals=2)
    html = page.read_text()
    assert html.count("<table") == len(TABLES) and html.count("data:image/png;base64,") == len(FIGURES)
    assert "model 0 &amp; co" in html and f"{len(TABLES) - 1}.00 (79.69)" in html
    links = [line for line in html.splitlines() if "../manuals/pages/" in line][0]
    assert links.index("pages/c.html") < links.index("pages/a.html") and "pages/b.html" not in links  # preferred first, then by id, 2 only


def test_page_shows_the_data_scaling_study_when_the_run_has_it(tmp_path):
    """The scaling target's table (in % for people) and figure join the page; without them the page is as before."""
    from PIL import Image

    from assemblybench.report.build import write_report_page

    tables, figs = tmp_path / "tables", tmp_path / "figures"
    for d in (tables, figs):
        d.mkdir(parents=True)
    for stem in TABLES:
        pd.DataFrame({"Model": ["m"], "PA (%)": ["1.00"]}).to_csv(tables / f"{stem}.csv", index=False)
    for stem in FIGURES:
        Image.new("RGB", (4, 4), "red").save(figs / f"{stem}.png")
    before = write_report_page(tables, figs, tmp_path / "before.html").read_text()
    assert "Data scaling" not in before
    pd.DataFrame({"n_train": [30, 60], "variant": "assemblydyno", "setting": "gt_order", "pa": [0.11, 0.185], "sr": 0.0,
                  "scd": [0.0194, 0.0169], "pa_lo": [0.064, 0.126], "pa_hi": [0.159, 0.25], "n_assemblies": 60,
                  "final_error_q25": [0.122, 0.104], "final_error_q50": [0.236, 0.219], "final_error_q75": [0.361, 0.341]}
                 ).to_csv(tables / "data_scaling.csv", index=False)
    Image.new("RGB", (4, 4), "blue").save(figs / "data_scaling.png")
    html = write_report_page(tables, figs, tmp_path / "after.html").read_text()
    assert html.count("<table") == before.count("<table") + 1
    assert html.count("data:image/png;base64,") == before.count("data:image/png;base64,") + 1
    assert ">Data scaling</h2>" in html and "on the 60 test assemblies" in html
    assert "<td>18.5</td>" in html and "21.9 [10.4, 34.1]" in html  # shares shown in %


def test_report_calls_out_models_that_do_not_beat_the_sanity_baselines(tmp_path):
    """The shared results folder plus both sanity baselines: rows in the main table, marks, and the page's note."""
    from PIL import Image

    from assemblybench.io import schema
    from assemblybench.report.result_tables import SANITY_MARK

    results = write_results(tmp_path / "results")
    # PA: assemblydyno 71 %, wo_text 70 %, manualpa 65 % (fixture); mean_pose 70 %, origin_identity 60 %
    for variant, base in (("mean_pose", 0.0), ("origin_identity", -10.0)):
        for setting in ("standard", "gt_order"):
            schema.write_table(full_metrics(variant, setting, base), results / "metrics" / variant / f"{setting}.parquet", schema.METRICS)
    assert _run(["--results", str(results), "--variants", str(results / "no_variants.tsv"), "--only", "tables"]) == 0
    main = pd.read_csv(results / "tables" / "main.csv", dtype=str, keep_default_na=False)
    std = main[main.Setting == "Standard setting"].set_index("Model")
    assert std.loc["Sanity: mean pose", "PA (%)"] == "70.00" and std.loc["Sanity: origin + identity", "PA (%)"] == "60.00"
    assert std.loc[f"w/o text {SANITY_MARK}", "Note"] == f"{SANITY_MARK} does not beat the better sanity baseline (mean_pose PA 70.00 %)"
    assert f"ManualPA {SANITY_MARK}" in std.index and std.loc["AssemblyDyno", "Note"] == ""
    assert std.loc["w/o trajectory", "PA (%)"].startswith("not run") and std.loc["w/o trajectory", "Note"] == ""
    assert r"w/o text \textdagger{}" in (results / "tables" / "main.tex").read_text()

    figs = results / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    for stem in FIGURES:  # the page only embeds them; tiny stand-ins keep this test fast
        Image.new("RGB", (4, 4), "red").save(figs / f"{stem}.png")
    assert _run(["--results", str(results), "--only", "page"]) == 0
    html = (results / "report" / "index.html").read_text()
    note = re.search(r'<p class="note">' + SANITY_MARK + r" Learned models whose static PA does not beat[^<]*</p>", html)
    assert note is not None
    assert note.group(0).count("w/o text") == 2 and note.group(0).count("ManualPA") == 2 and "AssemblyDyno" not in note.group(0)


def test_main_caption_says_simulated_metrics_are_on_a_seeded_subset(tmp_path):
    """n_sim_assemblies < n_assemblies in the metrics rows: the main table's column, its LaTeX caption,
    the page's caption and the README's caption say the simulated metrics are on a subset."""
    from PIL import Image

    from assemblybench.io import schema
    from assemblybench.report.readme import results_block
    from assemblybench.report.result_tables import SIM_ASSEMBLIES, sim_subset_note

    sentence = "Simulated metrics (sim PA / SR, seated PA / SR, seat dist, ACD / FCD and their executed quartiles) on a seeded subset of 8 of the 30 test assemblies"
    results = write_results(tmp_path / "results")
    assert _run(["--results", str(results), "--only", "tables"]) == 0
    main_csv = pd.read_csv(results / "tables" / "main.csv", dtype=str, keep_default_na=False)
    assert sim_subset_note(main_csv) == ""  # the fixture's rows have no n_sim_assemblies: nothing to say
    for path in [*(results / "metrics").glob("*/standard.parquet"), *(results / "metrics").glob("*/gt_order.parquet")]:
        frame = schema.read_table(path, schema.METRICS)
        agg = frame.assembly_id.isna() & frame.category.isna() & frame.step.isna() & frame.k.isna()
        frame.loc[agg & (frame.metric == "n_assemblies"), "value"] = 30.0
        extra = frame[agg & (frame.metric == "n_assemblies")].assign(metric="n_sim_assemblies", value=8.0)
        schema.write_table(pd.concat([frame, extra], ignore_index=True), path, schema.METRICS)
    assert _run(["--results", str(results), "--only", "tables"]) == 0
    main_csv = pd.read_csv(results / "tables" / "main.csv", dtype=str, keep_default_na=False)
    std = main_csv[main_csv.Setting == "Standard setting"].set_index("Model")
    assert std.loc["AssemblyDyno", SIM_ASSEMBLIES] == "8 of 30" and std.loc["w/o trajectory", SIM_ASSEMBLIES] == "-"
    assert sim_subset_note(main_csv).startswith(sentence) and "static metrics on all 30" in sim_subset_note(main_csv)
    assert sentence in (results / "tables" / "main.tex").read_text()
    figs = results / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    for stem in FIGURES:
        Image.new("RGB", (4, 4), "red").save(figs / f"{stem}.png")
    assert _run(["--results", str(results), "--only", "page"]) == 0
    html = (results / "report" / "index.html").read_text()
    caption = re.search(r'<p class="note">Test split\. Each cell[^<]*</p>', html)
    assert caption is not None and sentence in caption.group(0)  # in the main table's caption
    assert sentence in results_block(results, {})  # the README's copy of the caption


def test_approach_points_pair_each_moving_part_with_its_start():
    parts = {("a", "bolt"): {"approach_length": 0.3, "approach_reach": 0.5, "start_gap": 0.0},
             ("a", "plate"): {"approach_length": 0.1, "approach_reach": 1.2, "start_gap": 0.02},
             ("b", "pin"): {"approach_length": 0.2, "approach_reach": 0.9}}  # start not checked: not inside
    frame = metrics_frame("assemblydyno", "gt_order", {"pa": 0.5}, parts=parts)
    points = figures.approach_points(frame)
    assert points.loc[("a", "bolt")].tolist() == [0.3, 0.5, True]
    assert points.loc[("a", "plate")].tolist() == [0.1, 1.2, False]
    assert not points.loc[("b", "pin")].start_inside
    assert figures.approach_points(metrics_frame("x", "gt_order", {"pa": 0.5})).empty

