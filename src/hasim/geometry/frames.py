"""Horizontal map projections of lat/lon onto the local frame (DESIGN section 1).

The local frame has x east, y north (m); altitude is a separate coordinate and
never comes from these functions (a true ENU "up" would be off by kilometres
across a 600 km box, DESIGN 1).

* :func:`latlon_to_local` / :func:`local_to_latlon`: azimuthal equidistant
  projection about a centre ``(lat0, lon0)`` on a sphere. Distances and bearings
  from the centre are exact (great-circle), so a 300 km half-box keeps its scale.
  Undefined only at the centre's antipode.
* :func:`latlon_to_tangent_orthographic`: orthographic projection onto the plane
  tangent at ``(lat0, lon0)``, i.e. ``R`` times the east and north components of
  the unit position vector. This is how NASA DAIDALUS's default ``ENUProjection``
  maps lat/lon (spherical earth of radius :data:`DAIDALUS_EARTH_RADIUS_M`,
  tangent at the ownship); used to compare with its output. Valid on the near
  hemisphere only (angular distance < 90 deg).

Sphere radius: :data:`EARTH_MEAN_RADIUS_M` = 6371008.8 m, the IUGG mean radius
of the WGS-84 ellipsoid (``(2a + b)/3``), by default; every function takes
``radius_m`` to override it. Inputs and outputs are in degrees and metres,
arrays of any broadcastable shape (or floats).
"""

from __future__ import annotations

import math

import numpy as np

from hasim.types import FloatArray
from hasim.units import NM, deg_to_rad

__all__ = [
    "DAIDALUS_EARTH_RADIUS_M",
    "EARTH_MEAN_RADIUS_M",
    "great_circle_destination",
    "grid_heading_from_true",
    "latlon_to_local",
    "latlon_to_tangent_orthographic",
    "local_to_latlon",
]

EARTH_MEAN_RADIUS_M: float = 6371008.8
"""Mean earth radius (m) of the WGS-84 ellipsoid, (2a + b)/3 (IUGG)."""
DAIDALUS_EARTH_RADIUS_M: float = NM * 60.0 * 180.0 / math.pi
"""DAIDALUS's spherical earth (m): one minute of arc is one nautical mile (6366707.02 m)."""

_D2R = math.pi / 180.0


def _tangent_components(
    lat: FloatArray, lon: FloatArray, lat0: FloatArray, lon0: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """East, north and radial (towards the centre's zenith) unit-sphere components, radians in."""
    dlon = lon - lon0
    cl = np.cos(lat)
    east = cl * np.sin(dlon)
    north = np.cos(lat0) * np.sin(lat) - np.sin(lat0) * cl * np.cos(dlon)
    up = np.sin(lat0) * np.sin(lat) + np.cos(lat0) * cl * np.cos(dlon)
    return east, north, up


def latlon_to_tangent_orthographic(
    lat_deg: FloatArray | float,
    lon_deg: FloatArray | float,
    lat0_deg: FloatArray | float,
    lon0_deg: FloatArray | float,
    radius_m: float = EARTH_MEAN_RADIUS_M,
) -> tuple[FloatArray, FloatArray]:
    """Orthographic projection onto the plane tangent at (lat0, lon0): (x_east, y_north) m.

    ``x = R cos(lat) sin(dlon)``, ``y = R (cos(lat0) sin(lat) - sin(lat0) cos(lat) cos(dlon))``;
    the distance from the origin is ``R sin(c)`` with ``c`` the great-circle angle.
    Pass ``radius_m=DAIDALUS_EARTH_RADIUS_M`` to reproduce DAIDALUS.
    """
    lat = np.asarray(lat_deg, dtype=np.float64) * _D2R
    lon = np.asarray(lon_deg, dtype=np.float64) * _D2R
    lat0 = np.asarray(lat0_deg, dtype=np.float64) * _D2R
    lon0 = np.asarray(lon0_deg, dtype=np.float64) * _D2R
    east, north, _ = _tangent_components(lat, lon, lat0, lon0)
    return radius_m * east, radius_m * north


def latlon_to_local(
    lat_deg: FloatArray | float,
    lon_deg: FloatArray | float,
    lat0_deg: FloatArray | float,
    lon0_deg: FloatArray | float,
    radius_m: float = EARTH_MEAN_RADIUS_M,
) -> tuple[FloatArray, FloatArray]:
    """Azimuthal equidistant projection about (lat0, lon0): (x_east, y_north) in m.

    The point lands at distance ``R c`` from the origin (``c`` the great-circle
    angle from the centre) along its initial great-circle bearing from the
    centre. Computed as the orthographic components scaled by ``c / sin(c)``,
    with ``c = atan2(sin c, cos c)`` for accuracy at all distances.

    >>> x, y = latlon_to_local(1.0, 0.0, 0.0, 0.0)
    >>> round(float(x), 6), round(float(y), 3)
    (0.0, 111195.08)
    """
    lat = np.asarray(lat_deg, dtype=np.float64) * _D2R
    lon = np.asarray(lon_deg, dtype=np.float64) * _D2R
    lat0 = np.asarray(lat0_deg, dtype=np.float64) * _D2R
    lon0 = np.asarray(lon0_deg, dtype=np.float64) * _D2R
    east, north, up = _tangent_components(lat, lon, lat0, lon0)
    s = np.hypot(east, north)
    c = np.arctan2(s, up)
    k = np.where(s > 0.0, c / np.where(s > 0.0, s, 1.0), 1.0)
    return radius_m * k * east, radius_m * k * north


def local_to_latlon(
    x_east: FloatArray | float,
    y_north: FloatArray | float,
    lat0_deg: FloatArray | float,
    lon0_deg: FloatArray | float,
    radius_m: float = EARTH_MEAN_RADIUS_M,
) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`latlon_to_local`: (lat_deg, lon_deg), longitude in (-180, 180].

    Builds the unit position vector ``cos(c) P0 + sin(c) u`` (``P0`` the centre,
    ``u`` the unit tangent towards the bearing ``atan2(x, y)``, ``c = rho/R``)
    and converts with ``atan2``, which stays accurate near the poles.
    """
    x = np.asarray(x_east, dtype=np.float64)
    y = np.asarray(y_north, dtype=np.float64)
    lat0 = np.asarray(lat0_deg, dtype=np.float64) * _D2R
    lon0 = np.asarray(lon0_deg, dtype=np.float64) * _D2R
    rho = np.hypot(x, y)
    c = rho / radius_m
    # sin(c)/rho, with its limit 1/R at the centre.
    sc = np.where(rho > 0.0, np.sin(c) / np.where(rho > 0.0, rho, 1.0), 1.0 / radius_m)
    cc = np.cos(c)
    sl0, cl0 = np.sin(lat0), np.cos(lat0)
    sg0, cg0 = np.sin(lon0), np.cos(lon0)
    te, tn = x * sc, y * sc  # tangent-plane components of the unit vector
    # Unit vector = cc * P0 + te * e + tn * n, with P0 = (cl0 cg0, cl0 sg0, sl0),
    # e = (-sg0, cg0, 0), n = (-sl0 cg0, -sl0 sg0, cl0).
    ux = cc * cl0 * cg0 - te * sg0 - tn * sl0 * cg0
    uy = cc * cl0 * sg0 + te * cg0 - tn * sl0 * sg0
    uz = cc * sl0 + tn * cl0
    lat = np.arctan2(uz, np.hypot(ux, uy))
    lon = np.arctan2(uy, ux)
    lon_deg = np.rad2deg(lon)
    lon_deg = np.where(lon_deg <= -180.0, lon_deg + 360.0, lon_deg)
    return np.rad2deg(lat), lon_deg


def great_circle_destination(
    lat_deg: FloatArray | float,
    lon_deg: FloatArray | float,
    bearing_rad: FloatArray | float,
    distance_m: FloatArray | float,
    radius_m: float = EARTH_MEAN_RADIUS_M,
) -> tuple[FloatArray, FloatArray]:
    """Point reached along the great circle with initial bearing and distance: (lat, lon) deg.

    Bearing from north towards east (rad), distance in m along the sphere of
    radius ``radius_m``. Longitude in (-180, 180].
    """
    lat = np.asarray(lat_deg, dtype=np.float64) * _D2R
    lon = np.asarray(lon_deg, dtype=np.float64) * _D2R
    b = np.asarray(bearing_rad, dtype=np.float64)
    d = np.asarray(distance_m, dtype=np.float64) / radius_m
    sl, cl = np.sin(lat), np.cos(lat)
    sd, cd = np.sin(d), np.cos(d)
    lat2 = np.arcsin(np.clip(sl * cd + cl * sd * np.cos(b), -1.0, 1.0))
    dlon = np.arctan2(np.sin(b) * sd * cl, cd - sl * np.sin(lat2))
    lon2 = np.rad2deg(lon + dlon)
    lon2 = np.mod(lon2 + 180.0, 360.0) - 180.0
    lon2 = np.where(lon2 <= -180.0, lon2 + 360.0, lon2)
    return np.rad2deg(lat2), lon2


def grid_heading_from_true(
    lat_deg: FloatArray,
    lon_deg: FloatArray,
    true_deg: FloatArray,
    lat0_deg: float,
    lon0_deg: float,
    step_m: float = 50.0,
) -> FloatArray:
    """Grid heading (rad, (-pi, pi]) in the local frame of a true track at lat/lon.

    Central difference along the great circle of the track (+-``step_m``),
    projected with :func:`~hasim.geometry.frames.latlon_to_local`.
    """
    b = deg_to_rad(np.asarray(true_deg, dtype=np.float64))
    la1, lo1 = great_circle_destination(lat_deg, lon_deg, b, step_m)
    la0, lo0 = great_circle_destination(lat_deg, lon_deg, b, -step_m)
    x1, y1 = latlon_to_local(la1, lo1, lat0_deg, lon0_deg)
    x0, y0 = latlon_to_local(la0, lo0, lat0_deg, lon0_deg)
    out: FloatArray = np.arctan2(x1 - x0, y1 - y0)
    return out
