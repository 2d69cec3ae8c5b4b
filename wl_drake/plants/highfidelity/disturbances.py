"""The seeded, repeatable disturbances of the high-fidelity plant: the ground and the measurement noise.

The ground of eq. (H9) in :mod:`wl_drake.plants.highfidelity.physics` (a rolling-resistance field
along the travelled distance and a terrain gradient) and the table of measurement-noise samples. Each
draws from its own stream of ``numpy.random.default_rng([seed, k])``, so one seed fixes a run. The
terrain gradient is the site's constant slope (the site file's ``ground`` section, not seeded) plus
the seeded mean cross-fall and undulations.
"""

import math

import numpy as np

from wl_drake.plants.highfidelity.params import GroundParams, NoiseParams
from wl_drake.site.scenario import Ground


def checked_site_slope(site_slope) -> tuple[float, float]:
    """``site_slope`` = (s_x, s_y) as floats, checked as the site file's ``ground`` section is
    (finite, |s| <= ``MAX_SLOPE``); ``ValueError("site_slope.slope_x: ...")`` otherwise."""
    sx, sy = site_slope
    ground = Ground(slope_x=float(sx), slope_y=float(sy))
    try:
        ground.validate()
    except ValueError as e:
        raise ValueError(f"site_slope.{e}") from None
    return ground.gradient()


class GroundField:
    """The ground of eq. (H9): rolling-resistance field delta(s) and terrain gradient grad h.

    ``site_slope`` = (s_x, s_y): the site's constant gradient (-), :class:`wl_drake.site.scenario.Ground`;
    the rest is drawn from ``seed``.
    """

    def __init__(self, ground: GroundParams, seed: int, site_slope: tuple[float, float] = (0.0, 0.0)):
        sx, sy = checked_site_slope(site_slope)
        self.site_slope = (sx, sy)
        """The site's constant gradient (s_x, s_y) (-)."""
        self.sloped = sx != 0.0 or sy != 0.0
        """Whether the site is not flat."""
        rng = np.random.default_rng([seed, 1])
        n = max(int(round(ground.field_length / ground.field_spacing)), 8)
        white = rng.standard_normal(n)
        width = ground.rolling_resistance_correlation / ground.field_spacing
        if width > 0.0:
            lag = np.minimum(np.arange(n), n - np.arange(n)).astype(float)
            kernel = np.exp(-0.5 * (lag / width) ** 2)
            kernel /= math.sqrt(float(np.sum(kernel**2)))  # unit variance of the smoothed field
            smooth = np.real(np.fft.ifft(np.fft.fft(white) * np.fft.fft(kernel)))  # circular: periodic field
        else:
            smooth = white
        self.spacing = ground.field_spacing
        self.values = (ground.rolling_resistance_variation * smooth).tolist()
        self.n = n

        rng = np.random.default_rng([seed, 2])
        direction = rng.uniform(0.0, 2.0 * math.pi)
        self.mean_gradient = (
            ground.mean_cross_slope * math.cos(direction),
            ground.mean_cross_slope * math.sin(direction),
        )
        """The seeded mean cross-fall (-), a per-seed disturbance, not a site property."""
        # Site slope plus seeded mean, summed once; + 0.0 leaves a flat site's numbers bit for bit.
        self._base_gradient = (self.mean_gradient[0] + sx, self.mean_gradient[1] + sy)
        modes = []
        if ground.slope_modes > 0:
            amplitude = ground.slope_variation * math.sqrt(2.0 / ground.slope_modes)  # gradient RMS = variation
            for _ in range(ground.slope_modes):
                angle = rng.uniform(0.0, 2.0 * math.pi)
                wavelength = rng.uniform(ground.slope_wavelength_min, ground.slope_wavelength_max)
                phase = rng.uniform(0.0, 2.0 * math.pi)
                wavenumber = 2.0 * math.pi / wavelength
                modes.append(
                    (
                        wavenumber * math.cos(angle),
                        wavenumber * math.sin(angle),
                        phase,
                        amplitude * math.cos(angle),
                        amplitude * math.sin(angle),
                    )
                )
        self.modes = modes

    def delta(self, s: float) -> float:
        """Relative rolling-resistance variation at travelled distance ``s`` (linear interpolation)."""
        u = s / self.spacing
        i = math.floor(u)
        w = u - i
        i %= self.n
        return (1.0 - w) * self.values[i] + w * self.values[(i + 1) % self.n]

    def gradient(self, x: float, y: float, *, seeded: bool = True) -> tuple[float, float]:
        """Terrain gradient grad h at the world point (x, y) (-): the site slope, plus (``seeded``) the
        seeded mean cross-fall and undulations."""
        if not seeded:
            return self.site_slope
        gx, gy = self._base_gradient
        for kx, ky, phase, ax, ay in self.modes:
            c = math.cos(kx * x + ky * y + phase)
            gx += ax * c
            gy += ay * c
        return gx, gy


def noise_table(noise: NoiseParams, seed: int) -> np.ndarray:
    """(K, 5) seeded measurement-noise samples for [x_r, y_r, theta, gamma, speed]."""
    rng = np.random.default_rng([seed, 3])
    count = max(int(math.ceil(noise.horizon / noise.period)), 1)
    sigma = np.array([noise.position, noise.position, noise.heading, noise.articulation, noise.speed])
    return rng.standard_normal((count, 5)) * sigma
