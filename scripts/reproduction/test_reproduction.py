"""Tests of the report's machinery (standard library only; run by .ci/reproduce-check.sh):

    cd scripts && python3 -m unittest reproduction.test_reproduction
"""

from __future__ import annotations

import math
import random
import tomllib
import unittest
from pathlib import Path

from . import beyond, quick, refinement, render, sections, stats, tables
from .anchors import slug

SWEEPS = Path(__file__).resolve().parent.parent.parent / "sweeps"


class Stats(unittest.TestCase):
    def test_spearman_of_monotone_reversed_and_tied_data(self):
        xs = [1.0, 2.0, 3.0, 4.0, 5.0]
        self.assertAlmostEqual(stats.spearman(xs, [x ** 3 for x in xs]), 1.0)
        self.assertAlmostEqual(stats.spearman(xs, [-x for x in xs]), -1.0)
        # Ties share their mean rank: ranks of [1, 2, 2, 3] are 1, 2.5, 2.5, 4.
        self.assertEqual(stats.ranks([1.0, 2.0, 2.0, 3.0]), [1.0, 2.5, 2.5, 4.0])
        self.assertTrue(math.isnan(stats.spearman(xs, [7.0] * 5)))

    def test_onset_is_the_start_of_the_last_run_of_true(self):
        xs = [1.0, 2.0, 3.0, 4.0]
        self.assertEqual(stats.onset(xs, [False, True, True, True]), 2.0)
        self.assertEqual(stats.onset(xs, [True, False, True, True]), 3.0)
        self.assertIsNone(stats.onset(xs, [True, True, True, False]))
        self.assertEqual(stats.onset(xs, [True] * 4), 1.0)

    def test_first_crossing_interpolates_linearly(self):
        self.assertAlmostEqual(stats.first_crossing([1.0, 2.0, 3.0], [0.0, 0.05, 0.25], 0.1),
                               2.25)
        self.assertIsNone(stats.first_crossing([1.0, 2.0], [0.0, 0.05], 0.1))

    def test_the_ou_estimate_is_the_mean_distance_of_two_gaussian_headings(self):
        # Two independent deviations of variance D/K each: E|X − Y| by Monte Carlo, times the
        # (N − 1)/N of a reference agent that contributes 0.
        d, k, n = 0.04, 1.5, 100
        rng = random.Random(1)
        s = math.sqrt(d / k)
        m = 200_000
        mc = sum(abs(rng.gauss(0, s) - rng.gauss(0, s)) for _ in range(m)) / m
        self.assertAlmostEqual(stats.ou_theta_err(d, k, n) / (mc * (n - 1) / n), 1.0, delta=0.01)

    def test_wilson_interval_against_hand_values(self):
        # 5 of 10: the Wilson interval 0.2366–0.7634 (Agresti & Coull 1998, z = 1.96).
        lo, hi = stats.wilson(5, 10)
        self.assertAlmostEqual(lo, 0.2366, places=4)
        self.assertAlmostEqual(hi, 0.7634, places=4)
        # 0 of 20 keeps a nonzero upper end; 20 of 20 a lower end below 1.
        self.assertEqual(stats.wilson(0, 20)[0], 0.0)
        self.assertAlmostEqual(stats.wilson(0, 20)[1], 0.1611, places=4)
        self.assertAlmostEqual(stats.wilson(20, 20)[0], 1 - 0.1611, places=4)

    def test_the_half_crossing_is_interpolated_in_log_k(self):
        # 0.2 at K = 0.1 and 0.8 at K = 1: the middle in ln K is √(0.1 · 1).
        ks, ys = [0.01, 0.1, 1.0], [0.0, 0.2, 0.8]
        self.assertAlmostEqual(stats.log_half_crossing(ks, ys, 2), math.sqrt(0.1), places=12)
        # A crossing at the upper grid value itself.
        self.assertAlmostEqual(stats.log_half_crossing([1.0, 2.0], [0.0, 0.5], 1), 2.0)

    def test_an_onsets_sharpness_names_the_share_there_and_below(self):
        line = [{"r": r, "sync_fraction": v, "realizations": 10, "failed": f}
                for r, v, f in ((1.0, 0.1, 0), (1.5, 0.3, 0), (2.0, 0.6, 0), (2.5, 1.0, 2))]
        rs = [x["r"] for x in line]
        at = stats.onset(rs, [x["sync_fraction"] >= 0.5 for x in line])
        got = sections.onset_sharpness(line, rs, at)
        self.assertEqual(got["at_onset"]["r"], 2.0)
        self.assertEqual(got["at_onset"]["ci"], list(stats.wilson(6, 10)))
        self.assertEqual(got["below_onset"]["share"], 0.3)
        # The interval is over the successful realizations only: 8 of 8 at r = 2.5.
        self.assertEqual(sections.sync_ci(line[3]), stats.wilson(8, 8))
        # A filled mesh node carries no interval of its own; no onset, no row.
        self.assertIsNone(sections.sync_ci({"computed": False, "sync_fraction": 0.5}))
        self.assertEqual(sections.onset_sharpness(line, rs, None),
                         {"at_onset": None, "below_onset": None})
        self.assertEqual(tables.share_ci(0.6, (0.3127, 0.8318)), "60 % (31–83 %)")
        self.assertEqual(tables.share_ci(0.6, None), "60 % (filled)")

    def test_fig5s_unsettled_sentence_follows_its_counts(self):
        x = {"figures": {"unsettled": "u.png"},
             "unsettled": {"trend_max": 0.5, "computed": 40, "falling": 0,
                           "above_threshold": 0, "k_range": None, "r_range": None}}
        text = tables.fig5_100_unsettled({"fig5_100": x})
        self.assertIn("At 0 of the 40 computed points", text)
        self.assertIn("None of them is above θ_T", text)
        self.assertIn("(figures/u.png)", text)
        x["unsettled"] |= {"falling": 7, "above_threshold": 3, "k_range": [0.5, 2.0],
                           "r_range": [1.0, 1.4]}
        text = tables.fig5_100_unsettled({"fig5_100": x})
        self.assertIn("3 of them are still above θ_T, at K = 0.5 … 2 and r = 1 … 1.4", text)
        self.assertNotIn("None of them", text)
        # Numbers made before the key render no sentence rather than a wrong one.
        self.assertEqual(tables.fig5_100_unsettled({"fig5_100": {}}), "")
        self.assertEqual(tables.fig5_100_mean_vs_majority({"fig5_100": {}}), "")

    def test_mean_field_polarization_of_the_noisy_kuramoto_model(self):
        # I1(1)/I0(1) = 0.565159/1.266066 (Abramowitz & Stegun, table 9.8).
        self.assertAlmostEqual(stats.bessel_ratio(1.0), 0.565159 / 1.266066, places=6)
        # Zero up to K_c = 2D; just above it R² ≈ 2(K − K_c)/K_c·... grows from 0; R → 1 as
        # K/D → ∞ with 1 − R ≈ D/(2K).
        self.assertEqual(stats.mean_field_polarization(0.08, 0.04), 0.0)
        self.assertLess(stats.mean_field_polarization(0.081, 0.04), 0.2)
        r = stats.mean_field_polarization(100.0, 0.04)
        self.assertAlmostEqual((1 - r) / (0.04 / (2 * 100.0)), 1.0, delta=0.01)
        # The root solves the self-consistency it stands for.
        r = stats.mean_field_polarization(0.1, 0.04)
        self.assertAlmostEqual(stats.bessel_ratio(0.1 * r / 0.04), r, places=9)
        x = stats.half_polarization_x()
        self.assertAlmostEqual(stats.bessel_ratio(x), 0.5, places=12)

    def test_circular_mean_and_compass(self):
        deg, r = stats.circular_mean_deg([math.radians(a) for a in (350.0, 10.0)])
        self.assertAlmostEqual(min(deg, 360 - deg), 0.0, places=9)
        self.assertAlmostEqual(r, math.cos(math.radians(10)))
        self.assertEqual(stats.compass(0.0), "E")
        self.assertEqual(stats.compass(315.0), "SE")
        self.assertEqual(stats.compass(90.0), "N")
        self.assertAlmostEqual(stats.angle_gap_deg(350.0, 10.0), 20.0)


class Render(unittest.TestCase):
    def test_numbers_are_formatted_and_looked_up_by_path(self):
        numbers = {"a": {"b": [1.5e-7, 0.123456, 1234567.0], "s": "agrees", "n": 2100}}
        text = render.render("{{a.b.0}} {{a.b.1}} {{a.b.-1}} {{a.s|cap}} {{a.n}} "
                             "{{a.b.1|pct}}", numbers)
        self.assertEqual(text, "1.5e-7 0.123 1.23e6 Agrees 2,100 12 %")

    def test_bounds_read_as_words_at_their_limits(self):
        self.assertEqual(render.fmt(1.0, "atleast"), "all")
        self.assertEqual(render.fmt(0.95, "atleast"), "95 % or more")
        self.assertEqual(render.fmt(-1.0, "rhomax"), "-1.00 for every D (a perfect rank order)")
        self.assertEqual(render.fmt(-0.9, "rhomax"), "-0.90 or below for each D")

    def test_the_report_quotes_no_words_the_paper_does_not_say(self):
        # Wordings a referee found in the report: a bound past its limit, a quotation that is
        # not in the paper, a header that names another statistic than its column's.
        with open(Path(__file__).with_name("REPRODUCTION.md.in"), encoding="utf-8") as t:
            template = t.read()
        for wrong in ("a few degrees", "|pct}} or more", "|f2}} or below",
                      "realizations-all-agree", "mean θ_err < θ_T at every r from"):
            self.assertNotIn(wrong, template)
        with open(Path(__file__).with_name("tables.py"), encoding="utf-8") as t:
            self.assertNotIn("mean θ_err < θ_T at every r from", t.read())

    def test_a_number_the_file_lacks_stops_the_rendering(self):
        with self.assertRaises(render.RenderError):
            render.render("{{a.missing}}", {"a": {}})

    def test_a_skipped_section_is_replaced_by_its_notice(self):
        template = ("<!-- if skipped x -->\nwhy\n<!-- end skipped x -->\n"
                    "<!-- section x -->\n{{x.v}}\n<!-- end x -->\n"
                    "<!-- section y -->\n{{y.v}}\n<!-- end y -->\n")
        self.assertEqual(render.render(template, {"x": {"v": 1}, "y": {"v": 2}}), "1\n2\n")
        self.assertEqual(render.render(template, {"y": {"v": 2}}), "why\n2\n")
        # Without a block of its own, a skipped section gets the generic notice.
        bare = "<!-- section x -->\n{{x.v}}\n<!-- end x -->\n"
        self.assertIn("`--skip x`", render.render(bare, {}))

    def test_contradicted_claims_are_listed(self):
        self.assertEqual(render.failed_claims({"s": {"claims": {"holds": True}}}), "")
        warning = render.failed_claims({"s": {"claims": {"holds": True, "breaks": False}}})
        self.assertIn("s: breaks", warning)
        self.assertNotIn("holds", warning)


class Verdicts(unittest.TestCase):
    """Each verdict follows from the numbers beside it: a table or claim that says "yes" (or
    "agrees") where its own numbers say otherwise is a defect a referee found once."""

    def test_never_below_is_no_where_the_lowest_value_is_below(self):
        scheme = {"increment": "D·dt·ξ", "ratio": 8.0, "ratio_pred": 8.0,
                  "ou_max_deviation": 0.02, "polarization_k01_d004": 0.999,
                  "paper_level": True, "geo_mean": 1.77e-3, "floor_all_min": 5.58e-4,
                  "kmax": 2.0, "ou": [{"by_d": [{"measured": 1e-3, "predicted": 1e-3}]}]}
        text = tables.fig8a_schemes({"fig8a": {"schemes": {"drift-d": scheme}}})
        row = text.splitlines()[-1].split(" | ")
        self.assertTrue(row[-2].startswith("yes"), row)       # ≈ 10⁻³ as a magnitude
        self.assertTrue(row[-1].startswith("no (lowest 5.58e-4"), row)
        scheme["floor_all_min"] = 1.2e-3
        row = tables.fig8a_schemes({"fig8a": {"schemes": {"drift-d": scheme}}}) \
            .splitlines()[-1].split(" | ")
        self.assertTrue(row[-1].startswith("yes"), row)

    def test_a_threshold_on_the_grid_is_a_bracket_and_an_interpolation(self):
        line = {"bracket": [15.0, 20.0], "product_half": 17.4, "product": 20.0}
        self.assertEqual(tables.product_text(line), "17.4 (15, 20]")
        self.assertEqual(tables.product_text({"bracket": None, "product": 20.0}), "≤ 20")

    def test_a_prediction_is_confirmed_only_when_every_claim_holds(self):
        self.assertEqual(beyond.verdict({"a": True, "b": True}), "prediction confirmed")
        self.assertEqual(beyond.verdict({"a": False, "b": False}), "prediction refuted")
        self.assertIn("1 of 2", beyond.verdict({"a": True, "b": False}))

    def test_the_threshold_line_interpolates_the_half_crossing_in_ln_k(self):
        ks = [0.05, 0.1, 0.2]
        runs = {(1, 100.0, 0.05): [{"theta_err": 1.0, "status": "ok"}] * 4,
                (1, 100.0, 0.1): [{"theta_err": 1.0, "status": "ok"}] * 3
                + [{"theta_err": 0.0, "status": "ok"}],
                (1, 100.0, 0.2): [{"theta_err": 0.0, "status": "ok"}] * 3
                + [{"theta_err": 1.0, "status": "ok"}]}
        ln = beyond.threshold_line(ks, runs, (1, 100.0), 1e-5, 100.0)
        self.assertEqual(ln["sync"], [0.0, 0.25, 0.75])
        self.assertEqual(ln["k_min"], 0.2)
        self.assertEqual(ln["bracket"], [10.0, 20.0])
        # Halfway in ln K between 0.1 and 0.2: √0.02.
        self.assertAlmostEqual(ln["k_half"], math.sqrt(0.1 * 0.2))

    def test_fig8bc_calls_a_partly_ordered_flock_not_disordered(self):
        self.assertLess(sections.DISORDERED, 0.59)
        # Mean field at the paper's D = 0.04, K = 0.1: R ≈ 0.59, above the disordered bound.
        self.assertGreater(stats.mean_field_polarization(0.1, 0.04), sections.DISORDERED)


class Bilinear(unittest.TestCase):
    def test_a_plane_is_read_exactly_between_and_at_its_nodes(self):
        ks, rs = [0.0, 0.5, 2.0], [1.0, 2.0, 4.0, 5.0]
        grid = {(k, r): {"v": 3 * k - 2 * r + 1} for k in ks for r in rs}
        for k, r in ((0.25, 1.5), (2.0, 5.0), (0.0, 1.0), (1.3, 4.4)):
            self.assertAlmostEqual(refinement.bilinear(grid, ks, rs, k, r, "v"), 3 * k - 2 * r + 1)
        # A product k·r is bilinear too; a node without a value gives none.
        grid = {(k, r): {"v": k * r} for k in ks for r in rs}
        self.assertAlmostEqual(refinement.bilinear(grid, ks, rs, 1.0, 3.0, "v"), 3.0)
        grid[(0.5, 2.0)]["v"] = None
        self.assertIsNone(refinement.bilinear(grid, ks, rs, 0.25, 1.5, "v"))


class Carry(unittest.TestCase):
    @staticmethod
    def run_with(names: dict, earlier: dict, **flags) -> dict:
        """reproduce.run_sections over the fake sections `names` (name: what it returns)."""
        import argparse
        import importlib.util
        import sys
        spec = importlib.util.spec_from_file_location(
            "reproduce", Path(__file__).resolve().parent.parent / "reproduce.py")
        reproduce = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(reproduce)

        class FakeEngine:
            version, commit, cpu = "flocksweep test", "new", "cpu"
            sweep_log = {"b_preset": {"jobs": 2, "job_cpu_s": 1.0, "kernel": "avx2"}}
            found_finished, found_started = {"b_preset"}, set()
        saved = (dict(sections.SECTIONS), list(sections.NAMES), dict(sections.CHECKS))
        try:
            sections.SECTIONS.clear()
            sections.SECTIONS.update({n: (lambda e, v=v: v) for n, v in names.items()})
            sections.NAMES[:] = list(names)
            sections.CHECKS.clear()
            sections.CHECKS.update({"c": ("c_preset",)})
            args = argparse.Namespace(quick=False, skip=[], only=[], checks=False)
            vars(args).update(flags)
            # The sources' commit names what this run made (here not the binary's "new").
            reproduce.source_commit = lambda engine: "src"
            return reproduce.run_sections(FakeEngine(), args, earlier)
        finally:
            sections.SECTIONS.clear()
            sections.SECTIONS.update(saved[0])
            sections.NAMES[:] = saved[1]
            sections.CHECKS.clear()
            sections.CHECKS.update(saved[2])
            sys.modules.pop("reproduce", None)

    def test_only_runs_the_named_sections_and_carries_the_rest_with_their_commit(self):
        earlier = {"meta": {"commit": "old", "sweeps": {"a_preset": {"jobs": 1}},
                            "regeneration": {"wall_s": 60.0}},
                   "a": {"v": "earlier"}, "b": {"v": "earlier"}}
        out = self.run_with({"a": {"v": "ran"}, "b": {"v": "ran"}}, earlier, only=["b"])
        self.assertEqual(out["a"], {"v": "earlier"})
        self.assertEqual(out["b"], {"v": "ran"})
        self.assertEqual(out["meta"]["carried"], ["a"])
        self.assertEqual(out["meta"]["made_by"], {"a": "old", "b": "src"})
        self.assertEqual(out["meta"]["commit"], "new")
        self.assertEqual(set(out["meta"]["sweeps"]), {"a_preset", "b_preset"})
        # An --only run is no whole regeneration: the last one's record stays.
        self.assertEqual(out["meta"]["regeneration"], {"wall_s": 60.0})
        sentence = tables.carried(out)
        self.assertIn("a (`old`)", sentence)
        self.assertEqual(tables.carried({"meta": {"carried": []}}), "")

    def test_a_check_runs_only_with_checks_and_is_carried_otherwise(self):
        earlier = {"meta": {"commit": "old", "made_by": {"c": "older"},
                            "sweeps": {"c_preset": {"jobs": 9}, "gone": {"jobs": 1}}},
                   "c": {"v": "earlier"}}
        names = {"b": {"v": "ran"}, "c": {"v": "ran"}}
        out = self.run_with(names, earlier)
        self.assertEqual(out["c"], {"v": "earlier"})
        self.assertEqual(out["meta"]["carried"], ["c"])
        self.assertEqual(out["meta"]["made_by"]["c"], "older")
        # The check's sweep row comes with it; a row of no section this run used does not.
        self.assertEqual(set(out["meta"]["sweeps"]), {"b_preset", "c_preset"})
        self.assertTrue(out["meta"]["sweeps"]["c_preset"]["check"])
        self.assertFalse(out["meta"]["sweeps"]["b_preset"]["check"])
        regen = out["meta"]["regeneration"]
        self.assertEqual((regen["checks"], regen["found_finished"]), (False, ["b_preset"]))
        self.assertIn("with 1 of its 1 sweeps already there", tables.regeneration(out))
        self.assertEqual(self.run_with(names, earlier, checks=True)["c"], {"v": "ran"})
        # With no numbers file to carry it from, the check is left out and the report says how
        # to run it.
        out = self.run_with(names, None)
        self.assertNotIn("c", out)
        self.assertIn("c", out["meta"]["skipped"])
        # It is still a whole regeneration: the run's wall time is recorded as one.
        self.assertIn("regeneration", out["meta"])
        report = render.render("<!-- section c -->\nx\n<!-- end c -->\n", out)
        self.assertIn("--checks", report)


class Quick(unittest.TestCase):
    def test_every_preset_writes_back_as_the_same_toml(self):
        for path in sorted(SWEEPS.glob("*.toml")):
            spec = tomllib.loads(path.read_text())
            self.assertEqual(tomllib.loads(quick.to_toml(spec)), spec, path.name)

    def test_reduced_specs_keep_the_ends_and_whole_steps(self):
        spec = tomllib.loads((SWEEPS / "weak_coupling_t_end.toml").read_text())
        small = quick.reduce_spec(spec)
        self.assertEqual(small["realizations"], quick.REALIZATIONS)
        ks = small["grid"]["k"]
        self.assertEqual((ks[0], ks[-1]), (0.02, 0.2))
        self.assertLessEqual(len(ks), quick.MAX_VALUES)
        for t in small["grid"]["t_end"]:
            self.assertAlmostEqual(t / 0.01, round(t / 0.01), places=6)
        refine = quick.reduce_spec(tomllib.loads((SWEEPS / "fig5_k_r_adaptive.toml")
                                                 .read_text()))
        self.assertEqual(refine["refine"]["levels"], 1)
        self.assertEqual(refine["grid"]["k"], {"linspace": [0.0, 2.0, 5]})

    def test_axis_values_of_each_form(self):
        self.assertEqual(quick.axis_values({"linspace": [0.0, 1.0, 3]}), [0.0, 0.5, 1.0])
        self.assertEqual(quick.axis_values({"range": [1.0, 1.3, 0.1]}), [1.0, 1.1, 1.2, 1.3])
        self.assertEqual(quick.thin(list(range(10))), [0, 3, 6, 9])
        lg = quick.axis_values({"logspace": [-2.0, 0.0, 3]})
        self.assertEqual([round(v, 12) for v in lg], [0.01, 0.1, 1.0])


class Anchors(unittest.TestCase):
    def test_headings_become_githubs_anchors(self):
        self.assertEqual(slug("Fig. 1 — aggregation model, final positions"),
                         "fig-1--aggregation-model-final-positions")
        self.assertEqual(slug("Figs. 8b–c — snapshots (D = 0.04)"), "figs-8bc--snapshots-d--004")


if __name__ == "__main__":
    unittest.main()
