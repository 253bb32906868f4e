"""Physical constants, SI units, each with its source.

Earth: WGS-84 values as tabulated in Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed.
(2013), the IERS Conventions (2010), and the EGM2008 zonal coefficients (below).
"""

MU_EARTH = 3.986004418e14
"""Earth gravitational parameter [m^3/s^2] (EGM2008/WGS-84)."""

R_EARTH = 6378137.0
"""Earth equatorial radius [m] (WGS-84)."""

# Zonal harmonics: EGM2008 tide-free, unnormalised J_n = -sqrt(2n + 1) Cbar_n0 from the fully normalised
# coefficients of symbolic/data/egm2008_deg20.gfc (Pavlis et al. 2012, NGA): Cbar_20 =
# -0.484165143790815e-3, Cbar_30 = 0.957161207093473e-6, Cbar_40 = 0.539965866638991e-6, Cbar_50 =
# 0.686702913736681e-7, Cbar_60 = -0.149953927978527e-6. Their reference radius is 6378136.3 m; used with
# R_EARTH (WGS-84, 0.7 m larger) they are off by n * 1.1e-7 relative, far below what the zonal model neglects.
# (Until 2026-12 emcraft held older values labelled EGM2008: J5 -2.27296e-7 was 0.2 % off.)

J2_EARTH = 1.0826261738522227e-3
"""Earth J2 zonal coefficient [-] (EGM2008 tide-free, unnormalised: ``-sqrt(5) Cbar_20``)."""

J3_EARTH = -2.5324105185677225e-6
"""Earth J3 [-] (EGM2008 tide-free, unnormalised: ``-sqrt(7) Cbar_30``)."""

J4_EARTH = -1.6198975999169731e-6
"""Earth J4 [-] (EGM2008 tide-free, unnormalised: ``-3 Cbar_40``)."""

J5_EARTH = -2.2775359073083618e-7
"""Earth J5 [-] (EGM2008 tide-free, unnormalised: ``-sqrt(11) Cbar_50``)."""

J6_EARTH = 5.406665762838132e-7
"""Earth J6 [-] (EGM2008 tide-free, unnormalised: ``-sqrt(13) Cbar_60``)."""

OMEGA_EARTH = 7.292115e-5
"""Earth rotation rate [rad/s] (IERS Conventions 2010, nominal mean angular velocity)."""

F_EARTH = 1.0 / 298.257223563
"""Earth flattening [-] (WGS-84)."""

DAY = 86400.0
"""Day [s]."""

TROPICAL_YEAR_DAYS = 365.2422
"""Tropical year [day]; the sun-synchronous node rate is 2 pi / (365.2422 d) (Vallado 2013)."""

SUN_SYNC_RATE = 2.0 * 3.141592653589793 / (TROPICAL_YEAR_DAYS * DAY)
"""Sun-synchronous nodal precession rate [rad/s] (~1.991e-7)."""

MU_SUN = 1.32712440018e20
"""Sun gravitational parameter [m^3/s^2] (IERS 2010)."""

MU_MOON = 4.9028e12
"""Moon gravitational parameter [m^3/s^2] (Vallado 2013)."""

AU = 149597870700.0
"""Astronomical unit [m] (IAU 2012)."""

SOLAR_FLUX_1AU = 1361.0
"""Total solar irradiance at 1 AU [W/m^2] (Kopp & Lean 2011)."""

SPEED_OF_LIGHT = 299792458.0
"""Speed of light [m/s]."""

G0 = 9.80665
"""Standard gravity [m/s^2] (for specific impulse)."""

ARCSEC = 3.141592653589793 / (180.0 * 3600.0)
"""One arcsecond [rad]."""

DEG = 3.141592653589793 / 180.0
"""One degree [rad]."""
