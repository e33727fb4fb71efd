"""The look of skidlab's CLI figures, for matplotlib: one colour and marker per controller, the
axis labels with the units the CLI shows (delay in ms, failure rate in %), and the 5 % line.

The tables below mirror the Rust sources they come from (`src/analysis/plot/style.rs` for the
palette and markers, `src/columns.rs` and `src/analysis/plot/labels.rs` for the labels);
`analysis/check_style.py`, run by CI, fails when the two disagree.

    import skidlab_style as sty
    color, marker = sty.controller_style("dfl", ["lyapunov", "dfl"])
    ax.plot(sty.scaled("delay_s", x), 100 * rate, color=color, marker=marker)
    ax.set_xlabel(sty.axis_label("delay_s"))        # "delay [ms]"
"""
from __future__ import annotations

# Okabe & Ito (2008), in the order series take them (style.rs `OKABE_ITO`).
OKABE_ITO = [
    "#0072B2",  # blue
    "#D55E00",  # vermillion
    "#009E73",  # bluish green
    "#E69F00",  # orange
    "#CC79A7",  # reddish purple
    "#56B4E9",  # sky blue
    "#F0E442",  # yellow
    "#000000",  # black
]

# The built-in laws keep fixed slots; other laws take the next free slots in name order.
FIXED = ["lyapunov", "dfl"]

# style.rs `Marker` in slot order, as matplotlib marker codes.
MARKERS = ["o", "^", "s", "x"]

# The failure-rate threshold the CLI draws and boundaries default to.
THRESHOLD = 0.05

# (text, unit, factor): a column's label, and the factor that turns its value into that unit
# (columns.rs `Label`, labels.rs `DERIVED`). A unit starting with "×" is a multiple.
LABELS = {
    "noise_scale": ("noise scale", "× paper σ", 1.0),
    "step_s": ("integration step", "ms", 1000.0),
    "hold_s": ("hold", "ms", 1000.0),
    "delay_s": ("delay", "ms", 1000.0),
    "torque_limit_nm": ("torque limit", "N·m", 1.0),
    "mass_error": ("mass error", "%", 100.0),
    "mass_error_kg": ("mass error", "kg", 1.0),
    "inertia_error": ("inertia error", "%", 100.0),
    "plant_d0_m": ("plant d0", "m", 1.0),
    "d0_m": ("controller d0", "m", 1.0),
    "rolling_friction": ("rolling friction", "", 1.0),
    "lateral_friction": ("lateral friction", "", 1.0),
    "x0_offset_m": ("initial X offset", "m", 1.0),
    "y0_offset_m": ("initial Y offset", "m", 1.0),
    "theta0_offset_rad": ("initial heading offset", "rad", 1.0),
    "rms_error_m": ("RMS error", "m", 1.0),
    "max_error_m": ("max error", "m", 1.0),
    "margin_m": ("failure margin", "m", 1.0),
    "failure_rate": ("failure rate", "%", 100.0),
    "t_s": ("t", "s", 1.0),
    "x_m": ("X", "m", 1.0),
    "y_m": ("Y", "m", 1.0),
}


def controller_style(name: str, names) -> tuple[str, str]:
    """The colour and marker of controller `name` among `names` (every controller a figure
    shows), as the CLI gives them: the same law has the same look in every figure."""
    if name in FIXED:
        slot = FIXED.index(name)
    else:
        others = sorted({n for n in names if n not in FIXED})
        slot = len(FIXED) + (others.index(name) if name in others else 0)
    return OKABE_ITO[slot % 7], MARKERS[slot % 4]


def axis_label(column: str) -> str:
    """`delay [ms]`, `noise scale (× paper σ)`, `rolling friction`, or the column itself."""
    if column not in LABELS:
        return column
    text, unit, _ = LABELS[column]
    if not unit:
        return text
    if unit.startswith("×"):
        return f"{text} ({unit})"
    return f"{text} [{unit}]"


def factor(column: str) -> float:
    """The factor that turns a value of `column` into the unit of its label."""
    return LABELS.get(column, ("", "", 1.0))[2]


def scaled(column: str, values):
    """`values` of `column` in the unit its label shows (seconds → ms, fractions → %)."""
    f = factor(column)
    try:
        return values * f
    except TypeError:
        return [v * f for v in values]


def threshold_line(ax, threshold: float = THRESHOLD) -> None:
    """The threshold on a failure-rate axis in % (grey, dashed, labelled), as the CLI draws it."""
    ax.axhline(100 * threshold, color="#6e6e6e", linestyle="--", linewidth=1,
               label=f"{100 * threshold:g} % threshold")


def percent_axis(ax) -> None:
    """A failure-rate axis as the CLI's: 0–100 % with integer ticks."""
    from matplotlib.ticker import MaxNLocator
    ax.set_ylim(0, 100)
    ax.yaxis.set_major_locator(MaxNLocator(nbins=5, integer=True))
    ax.set_ylabel(axis_label("failure_rate"))
