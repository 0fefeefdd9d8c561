"""wheat_stubble, leymus2025 and residual_film reproduced: their screening and response-surface ANOVAs and equations.

Numbers are compared to their printed precision; where a paper's tables disagree with each
other the test shows the numbers on both sides (see tests/data/papers/README.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from calib.doe import Factor, read_factors
from calib.rsm import analyze_screening, fit_response_surface

PAPERS = Path(__file__).parent / "data" / "papers"


def assert_printed(value: float, printed: str) -> None:
    """``value`` rounds to the printed string (a number, scientific, or '< bound')."""
    text = str(printed).strip()
    if text.startswith("<"):
        assert value < float(text[1:]), f"{value} is not < {text[1:]}"
        return
    mantissa, _, exponent = text.upper().partition("E")
    decimals = len(mantissa.partition(".")[2])
    tolerance = 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exponent) if exponent else 0)
    assert abs(value - float(text)) <= tolerance * (1 + 1e-9), f"{value} does not print as {text}"


def assert_anova(fit, path: Path, skip: tuple[str, ...] = ()) -> None:
    """Every printed cell of an ANOVA CSV matches the fit's row (df exactly)."""
    table = pd.read_csv(path, dtype=str).fillna("")
    for printed in table.itertuples():
        if printed.source in skip:
            continue
        row = fit.row(printed.source)
        assert row.df == int(printed.df), printed.source
        assert_printed(row.ss, printed.ss)
        for mine, theirs in ((row.ms, printed.ms), (row.f, printed.F), (row.p, printed.p)):
            if theirs:
                assert_printed(mine, theirs)


def coded_factors(names) -> list[Factor]:
    return [Factor(name, -1.0, 1.0) for name in names]


# --- wheat_stubble -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("design", "anova", "prefix"),
    [
        ("wheat_stubble_pb_soil_table2.csv", "wheat_stubble_anova_soil_table3.csv", "x"),
        ("wheat_stubble_pb_straw_table6.csv", "wheat_stubble_anova_straw_table7.csv", "X"),
    ],
)
def test_wheat_stubble_screening_anovas(design, anova, prefix):
    """wheat_stubble's two 9-factor Plackett–Burman ANOVAs (Tables 3 and 7) follow from Tables 2 and 6."""
    data = pd.read_csv(PAPERS / "wheat_stubble" / design)
    factors = coded_factors([f"{prefix}{i}" for i in range(1, 10)])
    fit = fit_response_surface(data, factors, "repose_angle_deg", model="linear")
    assert_anova(fit, PAPERS / "wheat_stubble" / anova)


def test_wheat_stubble_straw_screening_fills_the_missing_p_value():
    """Table 7 prints no p for X9 (F 12.23); its F(1, 2) p-value is 0.0729."""
    data = pd.read_csv(PAPERS / "wheat_stubble" / "wheat_stubble_pb_straw_table6.csv")
    fit = fit_response_surface(
        data, coded_factors([f"X{i}" for i in range(1, 10)]), "repose_angle_deg", "linear"
    )
    assert fit.row("X9").p == pytest.approx(0.0729, abs=5e-5)


@pytest.fixture(scope="module")
def straw_ccd():
    factors = read_factors(PAPERS / "wheat_stubble" / "wheat_stubble_ccd_straw_factors.csv")
    return factors, pd.read_csv(PAPERS / "wheat_stubble" / "wheat_stubble_ccd_straw_table8.csv")


def test_wheat_stubble_straw_ccd_anova(straw_ccd):
    """Table 9 (quadratic CCD ANOVA with lack of fit) follows from Table 8; the text's R² 0.8033
    is 0.803353 truncated (rounded it prints 0.8034)."""
    factors, data = straw_ccd
    fit = fit_response_surface(data, factors, "repose_angle_deg")
    assert_anova(fit, PAPERS / "wheat_stubble" / "wheat_stubble_anova_straw_table9.csv")
    assert fit.statistics.r2 == pytest.approx(0.803353, abs=5e-7)
    assert np.floor(fit.statistics.r2 * 1e4) / 1e4 == pytest.approx(0.8033)


def test_wheat_stubble_straw_equation2_by_backward_elimination(straw_ccd):
    """Hierarchical backward elimination (alpha out 0.1) gives Eq. (2) and R² 0.7964 exactly."""
    factors, data = straw_ccd
    reduced = fit_response_surface(data, factors, "repose_angle_deg", reduce=True)
    assert set(reduced.terms) == {"X4", "X1", "X5", "X4:X1", "X4^2", "X5^2"}
    assert reduced.row("X4").p > 0.1  # kept: X4:X1 and X4^2 need it
    actual = reduced.surface.coefficients_actual
    printed = {
        "Intercept": "27.34760",
        "X4": "14.55381",
        "X1": "-24.57500",
        "X5": "48.68991",
        "X4:X1": "60.66667",
        "X4^2": "-43.94286",
        "X5^2": "-225.75166",
    }
    for term, text in printed.items():
        assert_printed(actual[term], text)
    assert_printed(reduced.statistics.r2, "0.7964")


def test_wheat_stubble_equation2_labels_the_x4_x1_interaction_as_x4x5(straw_ccd):
    """Eq. (2) prints 60.66667·X4X5, but 60.66667 is X4·X1's coefficient; X4·X5's is 1.379."""
    factors, data = straw_ccd
    full = fit_response_surface(data, factors, "repose_angle_deg").surface.coefficients_actual
    assert full["X4:X1"] == pytest.approx(60.66667, abs=5e-6)
    assert full["X4:X5"] == pytest.approx(1.37931, abs=5e-6)


@pytest.fixture(scope="module")
def soil_ccd():
    factors = read_factors(PAPERS / "wheat_stubble" / "wheat_stubble_ccd_soil_factors.csv")
    return factors, pd.read_csv(PAPERS / "wheat_stubble" / "wheat_stubble_ccd_soil_table4.csv")


def test_wheat_stubble_soil_ccd_anova(soil_ccd):
    """Table 5 follows from Table 4 (corrected); the x4² row is 7.44e-4 / 8.754e-5, minus signs lost."""
    factors, data = soil_ccd
    fit = fit_response_surface(data, factors, "repose_angle_deg")
    assert_anova(fit, PAPERS / "wheat_stubble" / "wheat_stubble_anova_soil_table5.csv", skip=("x4^2",))
    assert_printed(fit.row("x4^2").ss, "7.44E-4")
    assert_printed(fit.row("x4^2").f, "8.754E-5")
    assert_printed(fit.row("x4^2").p, "0.9927")


def test_wheat_stubble_soil_r2_values_are_swapped_in_the_text(soil_ccd):
    """The text gives R² 0.62 before and 0.7119 after reduction; the full model's is 0.7119
    (Table 5: 315.08 / 442.57) and the reduced model's 0.6200; Eq. (1)'s x7 terms are ×10⁻⁹."""
    factors, data = soil_ccd
    full = fit_response_surface(data, factors, "repose_angle_deg")
    assert_printed(full.statistics.r2, "0.7119")
    assert 315.08 / 442.57 == pytest.approx(0.7119, abs=5e-5)
    paper_terms = ["x5", "x4", "x3", "x7", "x3:x7", "x3^2"]
    reduced = fit_response_surface(data, factors, "repose_angle_deg", terms=paper_terms)
    assert_printed(reduced.statistics.r2, "0.62")
    actual = reduced.surface.coefficients_actual
    printed = {
        "Intercept": "18.37220",
        "x5": "16.02564",
        "x4": "12.20833",
        "x3": "17.80934",
        "x3^2": "-26.54514",
    }
    for term, text in printed.items():
        assert_printed(actual[term], text)
    assert_printed(actual["x7"], "-1.94936E-9")  # printed -1.94936 × 10^9
    assert_printed(actual["x3:x7"], "3.16282E-9")  # printed 3.16282 × 10^9


def test_wheat_stubble_soil_stepwise_elimination_keeps_x5_squared(soil_ccd):
    """Removing one term at a time keeps x5² (p < 0.1 once the others are gone); the paper
    dropped every term with p > 0.1 in the full model at once (x5² had p = 0.1399 there)."""
    factors, data = soil_ccd
    stepwise = fit_response_surface(data, factors, "repose_angle_deg", reduce=True)
    assert set(stepwise.terms) == {"x5", "x4", "x3", "x7", "x3:x7", "x5^2", "x3^2"}
    assert stepwise.row("x5^2").p < 0.1
    assert [t for t, _ in stepwise.removed_terms][0] == "x4^2"


# --- leymus2025 ----------------------------------------------------------------------------


def test_leymus2025_screening_anova():
    """Table 10 (9 factors, 12 runs) follows from Table 9's actual values and 4-decimal angles."""
    factors = read_factors(PAPERS / "leymus2025" / "leymus2025_pb_factors_table6.csv")
    data = pd.read_csv(PAPERS / "leymus2025" / "leymus2025_pb_table9.csv")
    screen = analyze_screening(data, factors, "repose_angle_deg", alpha=0.01)
    assert_anova(screen.fit, PAPERS / "leymus2025" / "leymus2025_anova_table10.csv")
    assert screen.significant() == ["F", "B", "E"]


@pytest.fixture(scope="module")
def leymus_bbd():
    factors = read_factors(PAPERS / "leymus2025" / "leymus2025_bbd_factors_table8.csv")
    data = pd.read_csv(PAPERS / "leymus2025" / "leymus2025_bbd_table12.csv")
    return fit_response_surface(data, factors, "repose_angle_deg")


def test_leymus2025_bbd_anova(leymus_bbd):
    """Table 13 (quadratic BBD ANOVA with lack of fit) follows from Table 12."""
    assert_anova(leymus_bbd, PAPERS / "leymus2025" / "leymus2025_anova_table13.csv")


def test_leymus2025_equation5_contradicts_table13(leymus_bbd):
    """Of Eq. (5)'s coefficients only the intercept and M·N agree with the data and Table 13:
    e.g. L is printed 2.91 but Table 13's SS 73.87 = 8·3.04², and L·M 0.5275 but 4.58 = 4·1.07²."""
    printed = json.loads((PAPERS / "leymus2025" / "leymus2025_equation5.json").read_text())["magnitudes"]
    coded = leymus_bbd.surface.coefficients_coded
    agree = sorted(
        t
        for t, v in printed.items()
        if abs(abs(coded[t]) - v) <= 0.5 * 10 ** -len(str(v).partition(".")[2])
    )
    assert agree == ["Intercept", "M:N"]
    assert np.sqrt(73.87 / 8) == pytest.approx(3.04, abs=0.005)
    assert np.sqrt(4.58 / 4) == pytest.approx(1.07, abs=0.005)
    assert coded["L"] == pytest.approx(3.0387, abs=1e-4) and coded["L:M"] == pytest.approx(
        -1.07, abs=1e-9
    )


# --- residual_film -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def drum_screening():
    data = pd.read_csv(PAPERS / "residual_film" / "residual_film_pb_table6.csv")
    factors = coded_factors([f"T{i}" for i in range(1, 10)])
    return analyze_screening(data, factors, "sigma_deg", dummies=["T10", "T11"])


def test_residual_film_screening_effects_contributions_and_ranks(drum_screening):
    """Table 7's effects, SS, % contributions (of the 15-run total) and ranks follow from Table 6."""
    table7 = pd.read_csv(PAPERS / "residual_film" / "residual_film_effects_table7.csv", dtype=str)
    by_term = {e.term: e for e in drum_screening.effects}
    for printed in table7.itertuples():
        effect = by_term[printed.term]
        tolerance = 0.5 * 10 ** -len(printed.standardized_effect.partition(".")[2])
        assert abs(effect.effect - float(printed.standardized_effect)) <= tolerance + 1e-12
        assert_printed(effect.ss, printed.ss)
        assert_printed(effect.contribution_percent, printed.contribution_pct)
        assert effect.rank == int(printed.rank)


def test_residual_film_curvature_and_dummies_stay_out_of_the_model(drum_screening):
    """Centre runs give a 1-df Curvature row; dummies and pure error make the 4-df residual."""
    fit = drum_screening.fit
    curvature = fit.row("Curvature")
    sigma = pd.read_csv(PAPERS / "residual_film" / "residual_film_pb_table6.csv")["sigma_deg"].to_numpy()
    factorial_mean, centre_mean = sigma[:12].mean(), sigma[12:].mean()
    assert curvature.ss == pytest.approx(12 * 3 * (factorial_mean - centre_mean) ** 2 / 15)
    assert (fit.row("Model").df, curvature.df, fit.row("Residual").df) == (9, 1, 4)
    assert (fit.row("Lack of Fit").df, fit.row("Pure Error").df) == (2, 2)
    dummy_ss = sum(e.ss for e in drum_screening.dummies)
    assert fit.row("Lack of Fit").ss == pytest.approx(dummy_ss)
    total = fit.row("Model").ss + curvature.ss + fit.row("Residual").ss
    assert total == pytest.approx(fit.row("Cor Total").ss)


def test_residual_film_text_calls_t5_significant_but_its_p_is_0_39(drum_screening):
    """The text carries T2, T3 and T5 forward as significant; only T2 and T3 have p < 0.05."""
    assert drum_screening.significant() == ["T2", "T3"]
    t5 = next(e for e in drum_screening.effects if e.term == "T5")
    assert t5.rank == 3 and t5.p == pytest.approx(0.391, abs=0.001)


def test_residual_film_table10_and_equation5_disagree_with_table9():
    """Table 10 and Eq. (5) agree with each other, not with Table 9's runs (T3·T5: 1.20 vs 4.39)."""
    factors = coded_factors(["T2", "T3", "T5"])
    fit = fit_response_surface(
        pd.read_csv(PAPERS / "residual_film" / "residual_film_bbd_table9.csv"), factors, "sigma_deg"
    )
    table10 = pd.read_csv(PAPERS / "residual_film" / "residual_film_anova_table10.csv").set_index("source")
    equation = json.loads((PAPERS / "residual_film" / "residual_film_equation5.json").read_text())[
        "coefficients"
    ]
    # What the data give, against what is printed:
    assert (
        fit.row("T3:T5").ss == pytest.approx(1.199, abs=1e-3) and table10.loc["T3:T5", "ss"] == 4.39
    )
    assert fit.row("T2").ss == pytest.approx(71.40, abs=0.005) and table10.loc["T2", "ss"] == 70.21
    assert (
        fit.surface.coefficients_coded["T3:T5"] == pytest.approx(0.5475)
        and equation["T3:T5"] == 1.05
    )
    # Rows that do agree: T5, T2·T5 and the pure error of the five centre runs.
    assert_printed(fit.row("T5").ss, "4.18")
    assert_printed(fit.row("T2:T5").ss, "9.025E-03")
    assert_printed(fit.row("Pure Error").ss, "2.86")
    # Table 10 and Eq. (5) are consistent: orthogonal terms have SS = 8 b² (main) or 4 b² (2FI).
    for term, multiplier in (("T2", 8), ("T3", 8), ("T2:T3", 4), ("T3:T5", 4)):
        b = equation[term]
        low, high = multiplier * (abs(b) - 0.005) ** 2, multiplier * (abs(b) + 0.005) ** 2
        assert low <= table10.loc[term, "ss"] <= high
    assert 261.34 / 266.02 == pytest.approx(0.9824, abs=5e-5)


def test_residual_film_optimum_lies_outside_its_design_and_its_conclusions_misprint_it():
    """The chosen solution (section 4.1 and the abstract: soil-soil static friction 0.38, rolling 0.08,
    residue-residue static friction 0.33) puts T5 at coded -1.4, outside the Box-Behnken box of Table 5
    (0.35-0.45), where Eq. (5) predicts 40.18 deg, near the 40.23 the repeats gave; the conclusions print
    the soil-soil rolling friction as 0.38, coded +5.6, where Eq. (5) gives -14.7 deg."""
    table5 = pd.read_csv(PAPERS / "residual_film" / "residual_film_bbd_factors_table5.csv").set_index("name")
    equation = json.loads((PAPERS / "residual_film" / "residual_film_equation5.json").read_text())["coefficients"]

    def coded(name, value):
        low, high = table5.loc[name, "low"], table5.loc[name, "high"]
        return (value - (low + high) / 2) / ((high - low) / 2)

    def sigma_deg(t2, t3, t5):
        x = {"T2": coded("T2", t2), "T3": coded("T3", t3), "T5": coded("T5", t5)}
        terms = {**x, "T2:T3": x["T2"] * x["T3"], "T2:T5": x["T2"] * x["T5"], "T3:T5": x["T3"] * x["T5"],
                 **{f"{k}^2": v * v for k, v in x.items()}}
        return equation["Intercept"] + sum(equation[k] * v for k, v in terms.items())

    assert coded("T5", 0.33) == pytest.approx(-1.4) and not table5.loc["T5", "low"] <= 0.33 <= table5.loc["T5", "high"]
    assert sigma_deg(0.38, 0.08, 0.33) == pytest.approx(40.18, abs=0.01)  # validated: 40.23 +- 1.09
    assert coded("T3", 0.38) == pytest.approx(5.6)
    assert sigma_deg(0.38, 0.38, 0.33) == pytest.approx(-14.67, abs=0.01)  # not an angle of repose at all
