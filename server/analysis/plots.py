"""Figs. 6 and 7: q_cockpit/elevator frequency responses (rigid, full, residualized, truncated)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flexflight.server.analysis.reduce import ZPK  # noqa: E402

FIGURES = {"C2": "fig6_C2_frequency_response.png", "C3": "fig7_C3_frequency_response.png"}
STYLES = {"rigid": ("k", "-"), "full": ("C0", "-"), "residualized": ("C2", "--"), "truncated": ("C3", ":")}


def bode_data(z: ZPK, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude (dB) and unwrapped phase (deg)."""
    g = z.frequency_response(omega)
    return 20 * np.log10(np.abs(g)), np.degrees(np.unwrap(np.angle(g)))


def plot_configuration(config: str, models: dict[str, ZPK], rigid: ZPK, path: Path) -> Path:
    omega = np.logspace(-2, 2, 800)
    fig, (ax_mag, ax_ph) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 7))
    for name, z in {"rigid": rigid, **models}.items():
        color, style = STYLES[name]
        mag, phase = bode_data(z, omega)
        ax_mag.semilogx(omega, mag, color=color, linestyle=style, label=name)
        ax_ph.semilogx(omega, phase, color=color, linestyle=style, label=name)
    ax_mag.set_ylabel("|q_cockpit / elevator|  (dB re 1 rad/s/deg)")
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_xlabel("frequency (rad/s)")
    fig_no = 6 if config == "C2" else 7
    ax_mag.set_title(f"Fig. {fig_no}: q(s)/delta(s), configuration {config} (flexflight)")
    for ax in (ax_mag, ax_ph):
        ax.grid(True, which="both", alpha=0.3)
    ax_mag.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(table: dict[str, dict[str, ZPK]], directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    rigid = table["C1"]["rigid"]
    return [plot_configuration(c, table[c], rigid, directory / name) for c, name in FIGURES.items()]
