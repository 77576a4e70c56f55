"""Independent NumPy versions of the formulas of docs/model.md, written from the document, not from the
Warp code: the references the tests hold the engine to."""

import numpy as np

WCA_CUTOFF = 2.0 ** (1.0 / 6.0)


def day_cycle(t, tau_day, phase=np.pi, tau0=1 / 16, b=4.0):
    return tau0 * (1.0 - np.sin(2 * np.pi * t / tau_day - phase)) ** b


def day_cycle_rate(t, tau_day, phase=np.pi, tau0=1 / 16, b=4.0):
    theta = 2 * np.pi * t / tau_day - phase
    return -tau0 * b * (1.0 - np.sin(theta)) ** (b - 1) * np.cos(theta) * 2 * np.pi / tau_day


def light(z, t, tau_day, k_d, i0=1.0, **kw):
    return i0 * np.exp(-k_d * z) * day_cycle(t, tau_day, **kw)


def light_rate(z, t, tau_day, k_d, i0=1.0, **kw):
    return i0 * np.exp(-k_d * z) * day_cycle_rate(t, tau_day, **kw)


def isolume(t, tau_day, i_star=0.85, i0=1.0, relative_to="i0", **kw):
    """I_*(t): i_star I0, or i_star I0 tau(t) (relative to the surface light now)."""
    return i_star * i0 * (day_cycle(t, tau_day, **kw) if relative_to == "surface_now" else 1.0)


def isolume_depth(t, tau_day, k_d, i_star=0.85, i0=1.0, relative_to="i0", **kw):
    """The depth where I(z, t) = I_*(t); -inf in the dark."""
    surface = i0 * day_cycle(t, tau_day, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(surface > 0, np.log(surface / isolume(t, tau_day, i_star, i0, relative_to, **kw)) / k_d,
                        -np.inf)


def target_depth(t, tau_day, k_d, h, i_star=0.85, i0=1.0, rule="niche_floor", relative_to="i0", **kw):
    surface = i0 * day_cycle(t, tau_day, **kw)
    iso = isolume_depth(t, tau_day, k_d, i_star, i0, relative_to, **kw)
    bright = surface > isolume(t, tau_day, i_star, i0, relative_to, **kw)
    if rule == "printed":
        return np.where(surface > 0, iso, h)
    if rule == "isolume":
        return np.where(bright, iso, h)
    return np.where(bright, np.maximum(h, iso), h)


def strategy(z, z_star, dIdt, k_d, w_up, w_down, L, R, z_iso=None, branch="target", surface="clamp",
             form="printed"):
    s = dIdt + k_d
    a1 = -(s + R) / L
    a2 = -(s - R) / L
    second = 2 * np.tanh(a2) - 1 if form == "printed" else np.tanh(a2) - 1
    below = 0.5 * w_up * (1 + np.tanh(a1)) + 0.5 * w_down * second
    dive = (z <= z_iso) if branch == "light" else (z < z_star)
    w = np.where(dive, -w_down, below)
    return np.where((np.asarray(z) <= 0) & (surface == "dirichlet"), 0.0, w)


def pair_separations(pos, lx, ly):
    """All r_i - r_j with the minimum image in x and y, and their squares (inf for i = j), in float64."""
    pos = np.asarray(pos, np.float64)
    d = pos[:, None, :] - pos[None, :, :]
    d[..., 0] -= lx * np.round(d[..., 0] / lx)
    d[..., 1] -= ly * np.round(d[..., 1] / ly)
    r2 = (d**2).sum(-1)
    np.fill_diagonal(r2, np.inf)
    return d, r2


def wca_forces(pos, lx, ly, epsilon=1.0):
    """O(N^2) WCA forces with the minimum image in x and y, in float64."""
    d, r2 = pair_separations(pos, lx, ly)
    inside = r2 < WCA_CUTOFF**2
    r2s = np.where(inside, r2, 1.0)
    inv6 = r2s**-3
    mag = np.where(inside, 24 * epsilon * inv6 * (2 * inv6 - 1) / r2s, 0.0)
    return (mag[..., None] * d).sum(1)


def min_pair_distance(pos, lx, ly):
    return float(np.sqrt(pair_separations(pos, lx, ly)[1].min()))


def langevin(lam):
    """<up.p> of the stationary gyrotactic law exp(lambda up.p): coth(lambda) - 1/lambda."""
    return 1.0 / np.tanh(lam) - 1.0 / lam


def abp_msd(t, u0, d_r, d_t=0.0):
    """3-D active Brownian MSD with <p(t).p(0)> = exp(-2 D_R t): tau = 1 / (2 D_R),
    MSD = 6 D_T t + 2 u0^2 tau [t - tau (1 - exp(-t / tau))]."""
    tau = 1.0 / (2.0 * d_r)
    return 6 * d_t * t + 2 * u0**2 * tau * (t - tau * (1 - np.exp(-t / tau)))


# ---------------------------------------------------------------------- background flows
# (docs/species_and_flow.md; grad[i, j] = du_i / dx_j, z depth, positive down)
def shear_layer(z, shear, depth, thickness):
    """u_x = S delta tanh((z - z0) / delta) and du_x/dz = S sech^2((z - z0) / delta)."""
    th = np.tanh((np.asarray(z, np.float64) - depth) / thickness)
    return shear * thickness * th, shear * (1.0 - th**2)


def shear_layer_curvature_bound(shear, thickness):
    """max |d^2 u_x / dz^2| of the shear layer: 2 S / delta max |sech^2 tanh| = 4 S / (3 sqrt(3) delta)."""
    return 4.0 * abs(shear) / (3.0 * np.sqrt(3.0) * thickness)


def taylor_green(points, speed, k_x, k_z):
    """u = U (sin kx x cos kz z, 0, -(kx/kz) cos kx x sin kz z) and its gradient (k, 3, 3)."""
    x, z = np.asarray(points, np.float64)[:, 0], np.asarray(points, np.float64)[:, 2]
    sx, cx, sz, cz = np.sin(k_x * x), np.cos(k_x * x), np.sin(k_z * z), np.cos(k_z * z)
    u = np.stack([speed * sx * cz, 0 * x, -speed * k_x / k_z * cx * sz], -1)
    grad = np.zeros((len(x), 3, 3))
    grad[:, 0, 0] = speed * k_x * cx * cz
    grad[:, 0, 2] = -speed * k_z * sx * sz
    grad[:, 2, 0] = speed * k_x**2 / k_z * sx * sz
    grad[:, 2, 2] = -speed * k_x * cx * cz
    return u, grad


def vorticity(grad):
    """curl u from the gradient (..., 3, 3)."""
    g = np.asarray(grad)
    return np.stack([g[..., 2, 1] - g[..., 1, 2], g[..., 0, 2] - g[..., 2, 0], g[..., 1, 0] - g[..., 0, 1]], -1)


def jeffery_in_linear_flow(p0, grad, shape_factor, t):
    """Jeffery's equation dp/dt = W p + G (E p - (p . E p) p) in a flow of constant gradient A
    (W = (A - A^T) / 2, E = (A + A^T) / 2) is solved by p(t) = q / |q|, q = exp((W + G E) t) p0:
    q' = B q gives (q / |q|)' = B p - (p . B p) p, and p . W p = 0."""
    from scipy.linalg import expm

    a = np.asarray(grad, np.float64)
    b = 0.5 * (a - a.T) + shape_factor * 0.5 * (a + a.T)
    q = np.asarray(p0, np.float64) @ expm(b * t).T
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def pedley_kessler_tilt(shear, tau_g):
    """The stable orientation of a deterministic gyrotactic swimmer in the shear u_x = S z (z
    down): p = (sin theta, 0, -cos theta) with dtheta/dt = -S / 2 - sin(theta) / tau_G, so
    sin(theta) = -S tau_G / 2, theta in (-pi/2, pi/2) (it swims up, tilted against the shear)."""
    s = -shear * tau_g / 2.0
    return np.array([s, 0.0, -np.sqrt(1.0 - s**2)])


def tumbling_period(shear, tau_g):
    """Beyond S tau_G / 2 = 1 the swimmer tumbles: the period of dtheta/dt = -S/2 - sin(theta)/tau_G
    is 2 pi / sqrt(S^2 / 4 - 1 / tau_G^2)."""
    return 2.0 * np.pi / np.sqrt(shear**2 / 4.0 - 1.0 / tau_g**2)


def wca_forces_mixed(pos, lx, ly, diameter, epsilon=1.0):
    """O(N^2) WCA forces of spheres of diameters sigma_i at the mixed sigma_ij = (sigma_i +
    sigma_j) / 2: U = 4 eps [(sigma_ij/r)^12 - (sigma_ij/r)^6] + eps for r < 2^(1/6) sigma_ij."""
    d, r2 = pair_separations(pos, lx, ly)
    sig = 0.5 * (np.asarray(diameter, np.float64)[:, None] + np.asarray(diameter, np.float64)[None, :])
    inside = r2 < (WCA_CUTOFF * sig) ** 2
    r2s = np.where(inside, r2, 1.0)
    s6 = (sig**2 / r2s) ** 3
    mag = np.where(inside, 24 * epsilon * s6 * (2 * s6 - 1) / r2s, 0.0)
    return (mag[..., None] * d).sum(1)
