"""Routes in (uastpr.inputs.routes_in): the operator's route files read, placed on the hubs and refused
with messages naming the file, the feature and the field."""

from __future__ import annotations

import json

import geopandas as gpd
import numpy as np
import pytest
import shapely

from uastpr.inputs.hubs import Hub
from uastpr.inputs.routes_in import RouteError, read_routes, route_flight_id
from uastpr.outputs import routes_io
from uastpr.physics.grid import lonlat_transformer
from uastpr.physics.ua import FlightHeights, UAType

CRS = "EPSG:28992"
EXTENT = (80500.0, 442000.0, 88500.0, 451000.0)
HUBS = [Hub("south", 84500.0, 446500.0), Hub("north", 84000.0, 449500.0)]
UA = ["small", "large"]
PROFILE = FlightHeights(hover_height_m=50, cruise_height_m=120, inbound_extra_height_m=10)
UA_SMALL = UAType(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15.0, cruise_speed_ms=12.0,
                  ascent_speed_ms=5.0, descent_speed_ms=3.0, frontal_area_m2=0.1, planform_area_m2=1.1)


def _features(rows):
    """A GeoJSON FeatureCollection (WGS 84) of routes given as (properties, [(x, y) in RD])."""
    feats = []
    for props, xy in rows:
        xy = np.asarray(xy, dtype=float)
        lon, lat = lonlat_transformer(CRS).transform(xy[:, 0], xy[:, 1])
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in zip(lon, lat)]}})
    return {"type": "FeatureCollection", "features": feats}


def _write(tmp_path, rows, name="routes.geojson"):
    p = tmp_path / name
    p.write_text(json.dumps(_features(rows)))
    return p


ROUTE_A = ({"route": "a", "flights_per_year": 3650, "ua_type": "small"}, [(84500.3, 446499.8), (85500, 447000)])
ROUTE_B = ({"route": "b", "flights_per_year": 100.5, "ua_type": "large", "cruise_height_m": 90, "hub": "north"},
           [(84010, 449490), (83000, 449000), (82500, 447500)])


def _read(path, **kw):
    return read_routes(path, CRS, hubs=HUBS, ua_names=UA, extent=EXTENT, min_cruise_height_m=50, **kw)


def test_geojson_routes_are_placed_on_their_hubs_in_the_grid_crs(tmp_path):
    r = _read(_write(tmp_path, [ROUTE_A, ROUTE_B]))
    assert list(r["route"]) == ["a", "b"]
    assert list(r["hub"]) == ["south", "north"]  # a: nearest hub within 50 m; b: by name
    assert r.crs == CRS
    first = [g.coords[0] for g in r.geometry]
    assert first[0] == (84500.0, 446500.0) and first[1] == (84000.0, 449500.0)  # snapped onto the hub
    # the other vertices survive the WGS 84 round trip (RD's datum shift is invertible to < 1 mm)
    np.testing.assert_allclose(r.geometry.iloc[1].coords[2], (82500, 447500), atol=1e-3)
    assert r["flights_per_year"].tolist() == [3650.0, 100.5]
    assert np.isnan(r["cruise_height_m"].iloc[0]) and r["cruise_height_m"].iloc[1] == 90.0
    # lengths from the snapped first vertex
    assert r["length_m"].iloc[1] == pytest.approx(np.hypot(1000, 500) + np.hypot(500, 1500), abs=1e-3)
    assert r["length_m"].iloc[0] == pytest.approx(r.geometry.iloc[0].length)


def test_a_route_id_depends_on_its_name_only(tmp_path):
    two = _read(_write(tmp_path, [ROUTE_A, ROUTE_B], "two.geojson"))
    extra = ({"route": "c", "flights_per_year": 1, "ua_type": "small"}, [(84500, 446500), (84000, 446000)])
    three = _read(_write(tmp_path, [extra, ROUTE_B, ROUTE_A], "three.geojson"))
    ids = dict(zip(three["route"], three["flight_id"]))
    assert ids["a"] == two["flight_id"].iloc[0] == route_flight_id("a")
    assert ids["b"] == two["flight_id"].iloc[1]
    assert len(set(ids.values())) == 3 and all(0 <= v < 2**62 for v in ids.values())



def test_route_flight_ids_fill_62_bits():
    """The ids are 62-bit hashes (route_flight_id's docstring): of 400 names none reaches 2**62 and
    about half lie at or above 2**61 (all 62 bits used)."""
    ids = np.array([route_flight_id(f"route {k}") for k in range(400)], dtype=object)
    assert all(0 <= v < 2**62 for v in ids)
    assert 150 < sum(v >= 2**61 for v in ids) < 250

def test_default_ua_type_fills_missing_ones(tmp_path):
    props = {"route": "a", "flights_per_year": 10}
    r = _read(_write(tmp_path, [(props, ROUTE_A[1])]), default_ua_type="large")
    assert r["ua_type"].tolist() == ["large"]


@pytest.mark.parametrize("change, message", [
    ({"ua_type": "heavy"}, "feature 0 ('a'): field 'ua_type' is 'heavy'; expected one of ['large', 'small']"),
    ({"hub": "east"}, "feature 0 ('a'): field 'hub' is 'east'; expected one of ['north', 'south']"),
    ({"flights_per_year": -3}, "feature 0 ('a'): field 'flights_per_year' is -3; expected a finite number > 0"),
    ({"flights_per_year": "many"}, "field 'flights_per_year' is 'many'; expected a number > 0"),
    ({"flights_per_year": None}, "feature 0 ('a'): no field 'flights_per_year'"),
    ({"cruise_height_m": 20}, "field 'cruise_height_m' is 20 m; expected at least the hover height 50 m"),
    ({"hub": "north"}, "field 'hub' is 'north', but the route starts 3042 m from it"),
])
def test_bad_attributes_name_file_feature_and_field(tmp_path, change, message):
    props = {**ROUTE_A[0], **change}
    path = _write(tmp_path, [(props, ROUTE_A[1])])
    with pytest.raises(RouteError) as err:
        _read(path)
    assert str(path) in str(err.value) and message in str(err.value)


def test_routes_that_leave_the_extent_or_start_nowhere_are_refused(tmp_path):
    far = ({"route": "far", "flights_per_year": 1, "ua_type": "small"}, [(84500, 446500), (88600, 446500)])
    with pytest.raises(RouteError, match=r"feature 0 \('far'\): vertex 1 at \(88600.0, 446500.0\) m leaves the "
                                         r"analysis extent"):
        _read(_write(tmp_path, [far]))
    loose = ({"route": "loose", "flights_per_year": 1, "ua_type": "small"}, [(84700, 446500), (85000, 446500)])
    with pytest.raises(RouteError, match=r"first vertex is 200 m from the nearest hub 'south'"):
        _read(_write(tmp_path, [loose], "loose.geojson"))
    dup = [ROUTE_A, ({**ROUTE_A[0]}, [(84500, 446500), (84000, 446000)])]
    with pytest.raises(RouteError, match=r"feature 1 \('a'\): field 'route': the name is also feature 0's"):
        _read(_write(tmp_path, dup, "dup.geojson"))


@pytest.mark.parametrize("name", ["../../ESCAPED", "/tmp/ESCAPED", "a/b", "..", "centrum noord", ".plan", "x" * 65])
def test_a_route_name_that_is_not_a_safe_file_name_is_refused(tmp_path, name):
    path = _write(tmp_path, [({**ROUTE_A[0], "route": name}, ROUTE_A[1])])
    with pytest.raises(RouteError) as err:
        _read(path)
    assert f"{path}: feature 0 ('{name}'): field 'route': {name!r} is not a safe name; expected a letter or digit" \
        in str(err.value)


def test_a_nan_vertex_is_refused_naming_the_feature(tmp_path):
    fc = _features([ROUTE_A, ROUTE_B])
    fc["features"][1]["geometry"]["coordinates"][1] = [float("nan"), 52.0]
    path = tmp_path / "nan.geojson"
    path.write_text(json.dumps(fc))  # Python's json writes NaN, which GDAL reads
    with pytest.raises(RouteError, match=r"nan.geojson: feature 1 \('b'\): vertex 1 is \(nan, 52.0\); expected finite "
                                         r"coordinates"):
        _read(path)


def test_projected_coordinates_in_a_geojson_without_a_crs_are_named(tmp_path):
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": ROUTE_A[0],
         "geometry": {"type": "LineString", "coordinates": [list(xy) for xy in ROUTE_A[1]]}}]}
    path = tmp_path / "rd.geojson"
    path.write_text(json.dumps(fc))  # RD metres, but a GeoJSON without a crs member is WGS 84
    with pytest.raises(RouteError, match=r"rd.geojson: feature 0 \('a'\): vertex 0 is \(84500.3, 446500\), not a "
                                         r"longitude/latitude; the file's CRS is EPSG:4326"):
        _read(path)


def test_a_feature_that_is_not_a_line_is_refused(tmp_path):
    gdf = gpd.GeoDataFrame({"route": ["p"], "flights_per_year": [1.0], "ua_type": ["small"]},
                           geometry=[shapely.Point(84500, 446500)], crs=CRS)
    path = tmp_path / "points.gpkg"
    gdf.to_file(path, driver="GPKG", engine="pyogrio")
    with pytest.raises(RouteError, match=r"points.gpkg: feature 0 \('p'\): geometry is a Point; expected a "
                                         r"LineString"):
        _read(path)


def test_a_folder_of_plans_and_kml_reads_back_the_exported_route(tmp_path):
    folder = tmp_path / "net"
    folder.mkdir()
    line = np.array([(84500.0, 446500.0), (85200.0, 446800.0), (85600.0, 447600.0)])
    plan = routes_io.route_plan(line, CRS, UA_SMALL, PROFILE)  # the pipeline's own export, the outbound mission
    (folder / "east.plan").write_text(routes_io.dumps(plan))
    # an operator's QGroundControl file may hold the round trip in one mission: its first leg is the route
    both = routes_io.route_plans(line, CRS, UA_SMALL, PROFILE)
    both["outbound"]["mission"]["items"] += both["return"]["mission"]["items"]
    (folder / "west.plan").write_text(routes_io.dumps(both["outbound"]))
    lon, lat = lonlat_transformer(CRS).transform(np.array([84000.0, 83500.0]), np.array([449500.0, 450000.0]))
    (folder / "north_loop.kml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        '<Placemark><name>n</name><LineString><coordinates>'
        + " ".join(f"{a:.9f},{b:.9f},0" for a, b in zip(lon, lat))
        + "</coordinates></LineString></Placemark></Document></kml>")
    (folder / "routes.csv").write_text("route,flights_per_year,ua_type,hub\neast,500,small,\nnorth_loop,20,large,north\n"
                                       "west,1,small,\n")
    r = _read(folder)
    assert list(r["route"]) == ["east", "north_loop", "west"]
    assert r.set_index("route").loc["west"].geometry.equals_exact(r.set_index("route").loc["east"].geometry, 1e-9)
    east = r.set_index("route").loc["east"]
    # the plan's first leg is the route: hub, the vertices (and the climb/descent points on them), destination
    xy = np.asarray(east.geometry.coords)
    assert shapely.LineString(line).hausdorff_distance(east.geometry) < 1e-3
    np.testing.assert_allclose(xy[-1], line[-1], atol=1e-3)
    assert east["cruise_height_m"] == 120.0  # the highest waypoint of the outbound leg
    assert r.set_index("route").loc["north_loop", "hub"] == "north"
    np.testing.assert_allclose(r.geometry.iloc[1].coords[1], (83500, 450000), atol=1e-3)


def test_a_folder_needs_its_table_and_a_row_per_file(tmp_path):
    folder = tmp_path / "net"
    folder.mkdir()
    plan = routes_io.route_plan(np.array([(84500.0, 446500.0), (85000.0, 446500.0)]), CRS, UA_SMALL, PROFILE)
    (folder / "a.plan").write_text(routes_io.dumps(plan))
    with pytest.raises(RouteError, match="needs routes.csv"):
        _read(folder)
    (folder / "routes.csv").write_text("route,flights_per_year,ua_type\nb,1,small\n")
    with pytest.raises(RouteError, match=r"routes.csv: no row for route file\(s\) \['a'\]"):
        _read(folder)
    (folder / "routes.csv").write_text("route,flights_per_year,ua_type\na,1,small\n")
    bad = dict(plan, fileType="Mission")
    (folder / "a.plan").write_text(json.dumps(bad))
    with pytest.raises(RouteError, match=r"a.plan: not a QGroundControl plan: at fileType"):
        _read(folder)


def test_payload_defaults_and_is_checked(tmp_path):
    light = ({**ROUTE_A[0], "payload_kg": 0}, ROUTE_A[1])
    r = _read(_write(tmp_path, [light, ROUTE_B]), default_payload_kg=2.5)
    assert r["payload_kg"].tolist() == [0.0, 2.5]
    bad = ({**ROUTE_A[0], "payload_kg": -1}, ROUTE_A[1])
    with pytest.raises(RouteError, match=r"field 'payload_kg' is -1; expected a finite number >= 0"):
        _read(_write(tmp_path, [bad], "bad.geojson"))


def test_legs_default_to_the_round_trip_and_are_checked(tmp_path):
    one = ({**ROUTE_A[0], "legs": "outbound"}, ROUTE_A[1])
    r = _read(_write(tmp_path, [one, ROUTE_B]))
    assert r["legs"].tolist() == ["outbound", "round_trip"]
    bad = ({**ROUTE_A[0], "legs": "both"}, ROUTE_A[1])
    with pytest.raises(RouteError, match=r"field 'legs' is 'both'; expected one of \['round_trip', 'outbound', "
                                         r"'return'\]"):
        _read(_write(tmp_path, [bad], "bad.geojson"))
