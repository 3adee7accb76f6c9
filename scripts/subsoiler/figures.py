"""PNG figures of the subsoiler sweep in the manner of the thesis's figures 7.4.1, 7.4.2, 7.5.1, 7.6.1, 7.6.2, E.1.1."""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cases  # noqa: E402


RUN_STYLE = {1: ("tab:blue", "o"), 2: ("tab:red", "s")}
THESIS_PAIR = ["no_vibration", "run1_12p7Hz"]  # figs 7.6.1 and 7.6.2 show these two runs ("run 1, 12 Hz")


def ordered(names):
    """Case names in table 6.2.1 order (cases.CASES), any others after them."""
    rank = {c.name: i for i, c in enumerate(cases.CASES)}
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


def thesis_pair_or_all(series):
    pair = [n for n in THESIS_PAIR if n in series]
    return pair if len(pair) == 2 else ordered(series)


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _thesis_points(thesis, run, key):
    pts = sorted((v["velocity_ratio"], v[key]) for k, v in thesis.items() if k[0] == run)
    return [p[0] for p in pts], [p[1] for p in pts]


def _our_points(results, run, key):
    pts = sorted((r.velocity_ratio, getattr(r, key)) for r in results.values() if r.run == run)
    return [p[0] for p in pts], [p[1] for p in pts]


def fig_7_4_1(path, results, thesis, field):
    """Draft reduction vs velocity ratio: ours, thesis (E.1.1/E.1.2), field at 12.7 Hz with its min-max bars."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for run in (1, 2):
        colour, marker = RUN_STYLE[run]
        x, y = _our_points(results, run, "draft_reduction")
        if x:
            ax.plot(x, y, marker=marker, color=colour, label=f"ours, run {run}")
        x, y = _thesis_points(thesis, run, "draft_reduction_pct")
        ax.plot(x, y, marker=marker, color=colour, ls="--", mfc="none", label=f"thesis, run {run}")
    if field and field.get("reduction_pct") is not None:
        lo, hi = field["reduction_min_pct"], field["reduction_max_pct"]
        v = field["reduction_pct"]
        ax.errorbar([field["velocity_ratio"]], [v], yerr=[[v - lo], [hi - v]], fmt="k^", capsize=4,
                    label=f"field 12.7 Hz (table 4.5.1; bars D.1.1 min-max)")
        ax.plot([field["velocity_ratio"]], [field["d11_average_pct"]], "kx", label="field, D.1.1 average")
    ax.set_xlabel("velocity ratio")
    ax.set_ylabel("draft reduction (%)")
    ax.set_title("Fig. 7.4.1: draft reduction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def fig_7_4_2(path, results, thesis):
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for run in (1, 2):
        colour, marker = RUN_STYLE[run]
        x, y = _our_points(results, run, "power_ratio")
        if x:
            ax.plot(x, y, marker=marker, color=colour, label=f"ours, run {run}")
        x, y = _thesis_points(thesis, run, "power_ratio")
        ax.plot(x, y, marker=marker, color=colour, ls="--", mfc="none", label=f"thesis, run {run}")
    ax.set_xlabel("velocity ratio")
    ax.set_ylabel("power ratio (total / no vibration)")
    ax.set_title("Fig. 7.4.2: power consumption")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def _case_label(name, r):
    return "no vibration" if r is None or r.run == 0 else f"run {r.run}, {r.frequency:g} Hz (ratio {r.velocity_ratio:.2f})"


TIME_LABEL = "time since the tine started (s)"  # the thesis's time axes start with the tine (6.2.1)


def tine_time(s):
    """(time since the tine started, mask of the rows from then on) of series s."""
    tt = s.time - s.params.start_time
    return tt, tt >= 0.0


def fig_time(path, series, results, quantity, ylabel, title, scale=1.0, names=None):
    """One line per case of quantity(series) against time (7.5.1 tine work, 7.6.1 kinetic energy, 7.6.2 tau_max)."""
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    for name in names or ordered(series):
        try:
            y = np.asarray(quantity(series[name]))
        except KeyError:
            continue
        r = results.get(name)
        ls = "-" if r is None or r.run != 2 else "--"
        lw = 2.0 if r is None or r.run == 0 else 1.0
        tt, keep = tine_time(series[name])
        ax.plot(tt[keep], scale * y[keep], ls=ls, lw=lw, label=_case_label(name, r))
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def fig_e_1_1(path, series, results):
    """Draft against time for every case with its steady-state window shaded and its mean drawn (fig. E.1.1)."""
    names = [n for n in ordered(series) if n in results]
    if not names:
        return None
    cols = min(3, len(names))
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False, sharex=True)
    for ax, name in zip(axes.flat, names):
        s, r = series[name], results[name]
        tt, keep = tine_time(s)
        t0 = s.params.start_time
        ax.plot(tt[keep], s.draft[keep], lw=0.6, color="0.4")
        ax.axvspan(r.window.t_start - t0, r.window.t_end - t0, color="tab:green", alpha=0.15)
        ax.hlines(r.draft, r.window.t_start - t0, r.window.t_end - t0, color="tab:red", lw=2,
                  label=f"mean {r.draft:.1f} N")
        ax.set_title(_case_label(name, r), fontsize=8)
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(TIME_LABEL)
    for ax in axes[:, 0]:
        ax.set_ylabel("draft (N)")
    fig.suptitle("Fig. E.1.1: draft force, steady-state window and mean")
    return _save(fig, path)


def sphere_name(series_by_case, wanted=None):
    """The measurement sphere of fig. 7.6.2 (sphere 4: 300 mm deep, in the tine's path): the name given, else
    the first sphere whose name ends in '4'."""
    names = sorted({n for s in series_by_case.values() for n in s.spheres})
    if wanted:
        return wanted if wanted in names else None
    for n in names:
        if n.endswith("4"):
            return n
    return None


def all_figures(out_dir, series, results, thesis, field, sphere=None):
    os.makedirs(out_dir, exist_ok=True)
    made = [fig_7_4_1(os.path.join(out_dir, "fig_7_4_1_draft_reduction.png"), results, thesis, field),
            fig_7_4_2(os.path.join(out_dir, "fig_7_4_2_power_ratio.png"), results, thesis),
            fig_time(os.path.join(out_dir, "fig_7_5_1_tine_work.png"), series, results, lambda s: s.tine_work,
                     "cumulative tine work (kJ)", "Fig. 7.5.1: work done by the tine on the particles", 1e-3),
            fig_time(os.path.join(out_dir, "fig_7_6_1_kinetic_energy.png"), series, results,
                     lambda s: s.energy("kinetic_per_particle"), "mean kinetic energy per particle (mJ)",
                     "Fig. 7.6.1: particle kinetic energy", 1e3, thesis_pair_or_all(series)),
            fig_time(os.path.join(out_dir, "fig_7_6_1_kinetic_energy_all.png"), series, results,
                     lambda s: s.energy("kinetic_per_particle"), "mean kinetic energy per particle (mJ)",
                     "Particle kinetic energy, every case", 1e3),
            fig_time(os.path.join(out_dir, "fig_kinetic_energy_total.png"), series, results,
                     lambda s: s.energy("kinetic"), "total kinetic energy (J)", "Kinetic energy of all particles")]
    e11 = fig_e_1_1(os.path.join(out_dir, "fig_E_1_1_draft_vs_time.png"), series, results)
    if e11:
        made.append(e11)
    name = sphere_name(series, sphere)
    if name:
        made.append(fig_time(os.path.join(out_dir, "fig_7_6_2_tau_max_sphere4.png"), series, results,
                             lambda s: s.tau_max(name), f"tau_max at sphere {name} (kPa)",
                             "Fig. 7.6.2: maximum shear stress at measurement sphere 4 (E.3.3)", 1e-3,
                             thesis_pair_or_all(series)))
    return made
