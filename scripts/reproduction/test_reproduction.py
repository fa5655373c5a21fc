"""Tests of the report's machinery (standard library only; run by .ci/reproduce-check.sh):

    cd scripts && python3 -m unittest reproduction.test_reproduction
"""

from __future__ import annotations

import math
import random
import tomllib
import unittest
from pathlib import Path

from . import quick, render, stats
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


class Anchors(unittest.TestCase):
    def test_headings_become_githubs_anchors(self):
        self.assertEqual(slug("Fig. 1 — aggregation model, final positions"),
                         "fig-1--aggregation-model-final-positions")
        self.assertEqual(slug("Figs. 8b–c — snapshots (D = 0.04)"), "figs-8bc--snapshots-d--004")


if __name__ == "__main__":
    unittest.main()
