"""The continuum twin of the dilute swarm: each phenotype class's depth density obeys a 1-D
advection-diffusion equation whose drift is Eq. 3's velocity plus the gyrotactic mean swimming
u0 <up.p>, and whose diffusivity is the vertical dispersion of a gyrotactic active Brownian
particle (docs/continuum.md).

- :func:`dispersion`: <up.p> and D_zz of a swimmer of given Pe, tau_G and u0;
- :func:`coefficients`: a batch of configs as the twin's torch tensors;
- :func:`solve`: the density of every class of a batch over time, batched in one tensor.

``python -m warp_dvm.continuum`` makes a run's twin in the run layout,
``python -m warp_dvm.continuum.phase_diagram`` the phase diagram, and
``python -m warp_dvm.continuum.fit`` fits continuous parameters by gradient.
"""

from .dispersion import dispersion, dispersion_torch
from .model import coefficients
from .solver import TwinFrames, solve

__all__ = ["TwinFrames", "coefficients", "dispersion", "dispersion_torch", "solve"]
