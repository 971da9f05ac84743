"""The panel under a video frame: errors inside their bounds, and the triggers.

One strip chart per controlled channel: the controlled error delta
(rho_e - rho_d, theta_e, phi_e; the PPC errors of Eqs. (22)-(24)) with the
band |delta| < varpi of the self-adjusting bound (23), and under it a raster
of the channel's trigger instants ((48)-(51): tau_u for rho, tau_q for
theta, tau_r for phi).  Live text gives t, delta, varpi and the trigger
counts; a channel's label lights up in the frame its trigger fires.

Cost: matplotlib (Agg) draws the panel twice, once, when the renderer
starts (the axes alone, and the axes with the whole run); each frame then
copies the "whole run" image up to the time cursor over the "axes alone"
image, a few array copies, and blits a few strings rendered by FreeType
(Pillow's ``ImageFont``, cached per string) -- no figure is drawn per frame.
"""

from __future__ import annotations

import math

import numpy as np

CHANNEL_LABELS = ("ρe − ρd (m)", "θe (rad)", "φe (rad)")
TRIGGER_NAMES = ("τu", "τq", "τr")
BG = (0.04, 0.07, 0.10)
FG = (0.85, 0.88, 0.90)
ERROR_RGB = "#ffb347"
BOUND_RGB = "#4fc3f7"
TRIGGER_RGB = "#b0bec5"
FAIL_RGB = "#ff5252"


class Text:
    """Strings drawn into uint8 RGB frames with FreeType through Pillow's public ImageFont API (no figure).

    The font file is matplotlib's DejaVu Sans Mono (both are runtime dependencies); Pillow's
    ``ImageFont.truetype`` / ``ImageDraw.text`` with a baseline anchor are stable since Pillow 8.
    """

    def __init__(self, size_px: float = 11.0):
        from matplotlib import font_manager
        from PIL import ImageFont

        self._font = ImageFont.truetype(font_manager.findfont("DejaVu Sans Mono"), max(1, int(round(size_px))))
        self.size = size_px
        self._cache: dict[str, tuple[np.ndarray, int]] = {}

    def _bitmap(self, s: str):
        """(coverage image in [0, 1], pixels below the baseline) of ``s``."""
        hit = self._cache.get(s)
        if hit is not None:
            return hit
        from PIL import Image, ImageDraw

        left, top, right, bottom = self._font.getbbox(s, anchor="ls")  # relative to the baseline's left end
        img = Image.new("L", (max(1, int(right - left)), max(1, int(bottom - top))), 0)
        ImageDraw.Draw(img).text((-left, -top), s, font=self._font, fill=255, anchor="ls")
        out = (np.asarray(img, dtype=np.float32) / 255.0, int(bottom))
        if len(self._cache) > 512:  # per-frame strings rarely repeat: keep the cache small
            self._cache.clear()
        self._cache[s] = out
        return out

    def draw(self, frame: np.ndarray, x: int, baseline: int, s: str, rgb=(255, 255, 255)):
        """Blend ``s`` into ``frame`` with its baseline at row ``baseline``."""
        if not s:
            return
        img, descent = self._bitmap(s)
        h, w = img.shape
        top = baseline - (h - descent)
        y0, x0 = max(top, 0), max(x, 0)
        y1, x1 = min(top + h, frame.shape[0]), min(x + w, frame.shape[1])
        if y1 <= y0 or x1 <= x0:
            return
        a = img[y0 - top : y1 - top, x0 - x : x1 - x, None]
        region = frame[y0:y1, x0:x1]
        region[:] = (region * (1.0 - a) + np.asarray(rgb, np.float32) * a).astype(np.uint8)

    def width(self, s: str) -> int:
        return self._bitmap(s)[0].shape[1]


def _axis_limit(delta, bound):
    """A y-range that shows the error and the bound's settled level; the
    bound's initial transient (tens of units at t = 0 in (23)) is clipped."""
    a = np.nanmax(np.abs(delta)) if np.isfinite(delta).any() else 1.0
    late = bound[len(bound) // 2 :] if len(bound) > 1 else bound
    b = np.nanmax(np.abs(late)) if np.isfinite(late).any() else a
    lim = 1.15 * max(a, b, 1e-3)
    return float(lim) if math.isfinite(lim) else 1.0


def _series(results, names, n):
    """The first of ``names`` the run logged (3 columns), else NaN."""
    for name in names:
        try:
            return results[name][:n]
        except KeyError:
            continue
    return np.full((n, 3), np.nan)


class Panel:
    """The strip-chart panel of a run, ``width`` x ``height`` pixels."""

    def __init__(self, results, width: int, height: int, n_valid: int | None = None):
        self.results = results
        self.width, self.height = width, height
        n = results.samples if n_valid is None else n_valid
        self.n = n
        self.t = results.time[:n]
        self.delta = _series(results, ("delta", "los"), n)
        self.bound = _series(results, ("bound",), n)  # NaN: a controller without a PPC bound
        self.triggered = results["triggered"][:n] > 0.5
        self.trigger_count = np.cumsum(self.triggered, axis=0)
        self.failure = results.failure
        self.text = Text(max(8.0, min(12.0, height / 12.0)))
        self._draw_images()
        self._last_k: int | None = None

    # -------------------------------------------------------------- images
    def _draw_images(self):
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        dpi = 100.0
        fig = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi, facecolor=BG)
        canvas = FigureCanvasAgg(fig)
        t = self.t
        t_end = float(self.results.scenario.get("simulation", {}).get("duration", t[-1] if len(t) else 1.0))
        t_end = max(t_end, float(t[-1]) if len(t) else 0.0, 1e-3)
        top_pad = (self.text.size * 1.9) / self.height  # room for the live text
        bottom_pad = 14.0 / self.height
        left = 0.055
        gap = 0.045
        w = (1.0 - left - 0.01 - 2 * gap) / 3.0
        data_artists = []
        self.axes_px = []
        for i in range(3):
            ax = fig.add_axes((left + i * (w + gap), bottom_pad + 0.16, w, 1.0 - top_pad - bottom_pad - 0.16))
            rax = fig.add_axes((left + i * (w + gap), bottom_pad, w, 0.13), sharex=ax)
            for a in (ax, rax):
                a.set_facecolor(BG)
                for sp in a.spines.values():
                    sp.set_color((0.4, 0.45, 0.5))
                a.tick_params(colors=FG, labelsize=6, length=2, pad=1)
            lim = _axis_limit(self.delta[:, i], self.bound[:, i])
            ax.set_xlim(0.0, t_end)
            ax.set_ylim(-lim, lim)
            ax.tick_params(labelbottom=False)
            ax.axhline(0.0, color=(0.35, 0.4, 0.45), lw=0.5)
            rax.set_ylim(0, 1)
            rax.set_yticks([])
            rax.tick_params(labelsize=6)
            b = np.where(np.isfinite(self.bound[:, i]), self.bound[:, i], np.nan)
            band = ax.fill_between(t, -b, b, color=BOUND_RGB, alpha=0.18, lw=0)
            (lo,) = ax.plot(t, -b, color=BOUND_RGB, lw=0.7)
            (hi,) = ax.plot(t, b, color=BOUND_RGB, lw=0.7)
            (err,) = ax.plot(t, self.delta[:, i], color=ERROR_RGB, lw=1.0)
            ti = t[self.triggered[:, i]]
            ticks = rax.vlines(ti, 0.1, 0.9, color=TRIGGER_RGB, lw=0.3)
            data_artists += [band, lo, hi, err, ticks]
            if self.failure is not None and self.failure.get("time") is not None:
                for a in (ax, rax):
                    data_artists.append(a.axvline(float(self.failure["time"]), color=FAIL_RGB, lw=1.0))
            self.axes_px.append((ax, rax))
        fig.text(
            0.003,
            1.0 - bottom_pad - 0.16 - 0.5 * (1 - top_pad - bottom_pad - 0.16),
            "δ, ±ϖ",
            rotation=90,
            va="center",
            color=FG,
            fontsize=6,
        )
        fig.text(0.003, bottom_pad + 0.065, "trig", rotation=90, va="center", color=FG, fontsize=5)
        for artist in data_artists:
            artist.set_visible(False)
        canvas.draw()
        self.empty = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        for artist in data_artists:
            artist.set_visible(True)
        canvas.draw()
        self.full = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        # pixel geometry: image rows run top-down, matplotlib's y bottom-up
        H = self.height
        self.geometry = []
        for ax, rax in self.axes_px:
            bb = ax.get_window_extent()
            rb = rax.get_window_extent()
            (x0, _), (x1, _) = ax.transData.transform([(0.0, 0.0), (t_end, 0.0)])
            self.geometry.append(
                dict(
                    x0=int(round(bb.x0)),
                    x1=int(round(bb.x1)),
                    top=int(round(H - bb.y1)),
                    bottom=int(round(H - rb.y0)),
                    a=(x1 - x0) / t_end,
                    b=x0,
                )
            )
        self.t_end = t_end

    # -------------------------------------------------------------- per frame
    def draw(self, frame: np.ndarray, k: int, y0: int, labels=(), view_width=None):
        """Draw the panel into ``frame`` rows y0.. and the view captions."""
        region = frame[y0 : y0 + self.height]
        region[:] = self.empty
        t = float(self.t[k])
        for g in self.geometry:
            c = int(min(max(round(g["a"] * t + g["b"]), g["x0"]), g["x1"]))
            region[:, g["x0"] : c] = self.full[:, g["x0"] : c]
            region[g["top"] : g["bottom"], c : c + 1] = 255
        fired = (
            self.triggered[self._last_k + 1 : k + 1].any(axis=0)
            if (self._last_k is not None and self._last_k < k)
            else self.triggered[k]
        )
        self._last_k = k
        txt = self.text
        base = int(round(txt.size * 1.35))
        for i, g in enumerate(self.geometry):
            d, b = self.delta[k, i], self.bound[k, i]
            s = f"{CHANNEL_LABELS[i].split(' ')[0]} {d:+.3f}"
            if math.isfinite(b):
                s += f" ϖ {b:.3g}"  # .3g: the bound can start in the hundreds
            ok = abs(d) < b if math.isfinite(b) else math.isfinite(d)
            txt.draw(region, g["x0"], base, s, (255, 200, 120) if ok else (255, 90, 90))
            tl = f"{TRIGGER_NAMES[i]} {int(self.trigger_count[k, i])}"
            txt.draw(region, g["x1"] - txt.width(tl), base, tl, (255, 255, 120) if fired[i] else (150, 165, 175))
        # captions over the views
        view_width = view_width or frame.shape[1]
        caption = f"t = {t:6.2f} s"
        txt.draw(frame, 6, base + 2, caption, (235, 240, 245))
        for j, name in enumerate(labels):
            txt.draw(frame, (j + 1) * view_width - txt.width(name) - 6, base + 2, name, (180, 200, 210))
        if self.failure is not None and self.failure.get("time") is not None and k >= self.n - 1:
            msg = (
                f"FAILED at t = {float(self.failure['time']):.3f} s ({self.failure.get('channel')}): "
                f"{self.failure.get('reason', '')}"
            )
            txt.draw(frame, 6, y0 - 8, msg[: max(10, int(frame.shape[1] / (0.62 * txt.size)))], (255, 90, 90))


__all__ = ["Panel", "Text"]
