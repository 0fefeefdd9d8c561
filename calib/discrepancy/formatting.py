"""The human table of a diagnosis (from its ``to_dict`` form, so a stored file prints the same)."""

from __future__ import annotations

__all__ = ["format_diagnosis"]


def _unit(unit: str) -> str:
    return "" if unit == "1" else f" {unit}"


def _g(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def format_diagnosis(data: dict) -> str:
    """Residual table, tests, ranking, chosen effect and gap as plain text."""
    lines = [f"Model discrepancy: case {data['case']['name']}", ""]
    base = data["base_calibration"]
    lines.append("Base calibration: " + ", ".join(f"{k} = {_g(v, 4)} ± {_g(base['standard_errors'].get(k), 2)}"
                                                  for k, v in base["params"].items())
                 + f" (chi2 = {_g(base['chi2'], 4)}, "
                   f"{_counts(base.get('model_runs'), base.get('from_cache'), base['evaluations'])})")
    if "converged" in base:
        continued = f", continued after {base['continued_after']}" if base.get("continued_after") else ""
        state = "converged" if base["converged"] else "NOT converged"
        lines.append(f"  {state} after {base['iterations']} iterations{continued}: {base['stop_reason']}")
        for name in base.get("unresolved", []):
            lines.append(f"  {name}: its finite-difference change is inside the simulation noise (RMS z "
                         f"{_g(base['fd_rms_z'].get(name), 2)} at a step of {_g(base['jacobian_steps'].get(name), 2)} "
                         f"of its range): its slope and standard error are not resolved")
    for row in data.get("noise", {}).get("replicate_scatter", []):
        if row["source"] == "condition":
            lines.append(f"Noise: {row['condition']} {row['observable']} scatters more than the rest of its test type "
                         f"(sd {row['sd']:.3g} against {row['type_sd']:.3g}, p = {row['p_noisier']:.2g}): it keeps its "
                         "own sd")
    lines += ["", "Residuals (measured - simulated; * = held out):",
              f"  {'condition':<16} {'observable':<20} {'measured':>10} {'simulated':>10} {'residual':>9} {'sigma':>7} "
              f"{'z':>6}"]
    for row in data["residuals"]:
        mark = "*" if row["held_out"] else " "
        lines.append(f" {mark}{row['condition']:<16} {row['observable']:<20} {row['measured']:>10.4g} "
                     f"{row['simulated']:>10.4g} "
                     f"{row['residual']:>9.3g} {row['sigma']:>7.2g} {row['z']:>6.2f}")
    lof = data["lack_of_fit"]
    lines += ["", f"Lack of fit: chi2 = {_g(lof['chi2'], 4)} on {lof['dof']} dof, F = {_g(lof['f_ratio'])} "
                  f"against {lof['pure_error_dof']} pure-error dof, p = {_g(lof['p_value'])}"]
    for trend in data["trends"]:
        lines.append(f"Trend of {trend['observable']} residual vs {trend['variable']}: slope {trend['slope']:.3g} "
                     f"± {trend['slope_se']:.2g} per unit, p = {trend['p_value']:.2g}")
    for drift in data["drift"]:
        outside = ", ".join(drift["outside_95"]) or "none"
        lines.append(f"Drift of {drift['factor']} calibrated per condition: chi2 = {drift['chi2']:.3g} on "
                     f"{drift['dof']} dof, "
                     f"p = {drift['p_value']:.2g}; 95 % interval excludes the joint value at: {outside}")
    if data.get("profile"):
        prof = data["profile"]
        lines.append(f"Profile shape ({prof['observable']}): measured {prof['mean_measured']:.3g}, simulated "
                     f"{prof['mean_simulated']:.3g} on average; chi2 = {prof['chi2']:.3g} on {prof['dof']} dof, p = "
                     f"{prof['p_value']:.2g}")
    lines += ["", "Candidate effects (screening, linearised, beyond re-tuning the base):",
              f"  {'rank':>4} {'effect':<24} {'dAIC':>8} {'p(Holm)':>9} {'explained':>9}  strength"]
    for row in data["ranking"]["candidates"]:
        if row["testable"]:
            strength = ", ".join(f"{k} = {v:.3g}{_unit(row['units'][k])}" for k, v in row["strength"].items())
            strength += " (at range limit)" if row.get("at_bound") else ""
            lines.append(f"  {row['rank']:>4} {row['effect']:<24} {row['delta_aic']:>8.1f} {row['p_holm']:>9.2g} "
                         f"{100 * row['fraction_explained']:>8.0f}%  {strength}")
        else:
            lines.append(f"  {'-':>4} {row['effect']:<24} {row['reason']}")
    for skip in data["ranking"]["skipped"]:
        lines.append(f"  {'-':>4} {skip['effect']:<24} skipped: {skip['reason']}")
    for confirmation in data["confirmations"]:
        status = ("confirmed" if confirmation["confirmed"]
                  else f"not confirmed{': ' + confirmation['reason'] if confirmation['reason'] else ''}")
        left = confirmation.get("lack_of_fit_after")   # absent from a diagnosis of schema 1
        if confirmation["confirmed"] and left is not None and not confirmation["explains_residual"]:
            status = (f"confirmed, but explains {100 * confirmation['fraction_explained']:.0f} % and leaves a "
                      f"significant lack of fit: not named")
        held = ""
        if confirmation["held_out_z_rmse_before"] is not None:
            held = (f", held-out z RMSE {confirmation['held_out_z_rmse_before']:.2f} -> "
                    f"{confirmation['held_out_z_rmse_after']:.2f}")
        if confirmation.get("held_out_chi2_after_with_parameters") is not None:
            held += (f" (held-out chi2 {confirmation['held_out_chi2_before']:.3g} -> "
                     f"{confirmation['held_out_chi2_after_with_parameters']:.3g} with the parameters' uncertainty, "
                     f"noise allows +{confirmation['held_out_growth_limit']:.3g})")
        if left is not None and left["p_value"] is not None:
            held += f", lack of fit left p = {left['p_value']:.2g}"
        restart = confirmation.get("restart")
        if restart:
            held += (f", started again from {restart['start']}: chi2 {restart['chi2']:.4g}"
                     f"{' (kept)' if restart['kept'] else ' (not kept)'}")
        if confirmation["chi2_after"] > confirmation["chi2_before"]:
            status = ("its search ended above the base's chi-square, which it matches with the effect at the base "
                      f"model's own value: the recalibration did not get back to the base's fit; {status}")
        lines.append(
            f"Recalibrated with {confirmation['effect']}: chi2 {confirmation['chi2_before']:.4g} -> "
            f"{confirmation['chi2_after']:.4g}, p = {confirmation['p_value']:.2g}{held} "
            f"({status}{', chosen' if confirmation.get('chosen') else ''}"
            f"{'; as good a fit as ' + ', '.join(confirmation['tied_with']) if confirmation.get('tied_with') else ''})")
    lines += ["", "Gap (RMSE per observable; standardised RMSE z):",
              f"  {'':<10} {'group':<12} " + " ".join(f"{o:>20}" for o in data["gap"]["before"]["rmse"]["all"])
              + f" {'z':>6}"]
    for label in ("before", "after"):
        gap = data["gap"][label]
        if gap is None:
            continue
        for group in ("calibration", "held_out", "all"):
            if gap["z_rmse"][group] is None:
                continue
            values = " ".join(f"{_g(gap['rmse'][group].get(o)):>20}" for o in data["gap"]["before"]["rmse"]["all"])
            lines.append(f"  {label:<10} {group:<12} {values} {gap['z_rmse'][group]:>6.2f}")
            beyond = " ".join(f"{_g(gap['rmse_beyond_noise'][group].get(o)):>20}"
                              for o in data["gap"]["before"]["rmse"]["all"])
            lines.append(f"  {'':<10} {'beyond noise':<12} {beyond}")
        for error in gap["held_out_errors"]:
            lines.append(f"  {label:<10} held out {error['condition']} {error['observable']}: residual "
                         f"{error['residual']:.3g} (z = {error['z']:.2f})")
        worst = gap["worst"]
        lines.append(f"  {label:<10} worst: {worst['condition']} {worst['observable']} residual "
                     f"{worst['residual']:.3g} (z = {worst['z']:.2f})")
    lines += ["", "Model evaluations: "
              + _counts(data.get("model_evaluations"), data.get("cache_hits"), data.get("model_evaluations"))]
    for lost in data.get("lost_runs") or []:
        lines.append(f"  lost run (left out where its condition had other seeds): condition {lost['condition']} "
                     f"({lost['rig']}), seed {lost['seed']}: {lost['reason']}")
    lines += ["", data["verdict"]]
    return "\n".join(lines)


def _counts(model_runs, from_cache, evaluations) -> str:
    """``42 model runs, 18 from cache`` (a diagnosis stored before the two were counted apart: its total)."""
    if model_runs is None or from_cache is None:
        return f"{evaluations} model evaluations"
    return f"{model_runs} model runs, {from_cache} from cache"
