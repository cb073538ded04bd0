"""SORA volumes (uastpr.studies.sora.volumes) and their KML (uastpr.outputs.kml): the nesting and sizes of the
volumes, the document as GDAL's two KML readers (LIBKML, Google's reference library QGIS uses,
and GDAL's own KML driver) read it, and the KML 2.2 rules the checker enforces."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import shapely

from uastpr.outputs import kml
from uastpr.studies import sora

LINE = shapely.LineString([(85000.0, 446000.0), (86000.0, 446000.0)])        # RD New, 1 km east
LOOP = shapely.LineString([(85000.0, 447000.0), (85600.0, 447000.0), (85600.0, 447600.0), (85000.0, 447600.0),
                           (85000.0, 447000.0)])                                # a closed loop: holes


def _vols(geom, route, buffer_m=40.0):
    return [{"route": route, **v} for v in sora.volumes(geom, flight_geography_half_width_m=7.0,
                                                        operational_volume_half_width_m=11.0, buffer_m=buffer_m,
                                                        max_height_m=130.0, contingency_height_m=15.0)]


def test_the_volumes_nest_and_have_the_buffered_areas_of_a_straight_route():
    vols = sora.volumes(LINE, flight_geography_half_width_m=7.0, operational_volume_half_width_m=11.0,
                        buffer_m=40.0, max_height_m=130.0, contingency_height_m=15.0)
    assert [v["volume"] for v in vols] == list(sora.VOLUMES)
    for v, w in zip(vols, (7.0, 11.0, 51.0)):
        assert v["half_width_m"] == w
        # a stadium: 2 w L + π w² (round caps drawn with 32 segments a quarter: 1e-3 of π w²)
        assert v["geometry"].area == pytest.approx(2 * w * 1000.0 + math.pi * w * w, rel=1e-4)
    fg, cv, grb = (v["geometry"] for v in vols)
    assert cv.contains(fg) and grb.contains(cv)
    assert grb.equals(sora.footprint(LINE, 11.0, 40.0))           # the iGRC footprint
    assert [(v["floor_m"], v["ceiling_m"]) for v in vols] == [(0.0, 130.0), (0.0, 145.0), (0.0, 0.0)]


@pytest.mark.parametrize("fg, ov", [(0.0, 11.0), (12.0, 11.0), (-1.0, 11.0)])
def test_a_flight_geography_outside_the_operational_volume_is_refused(fg, ov):
    with pytest.raises(ValueError, match="sora.flight_geography_half_width_m"):
        sora.volumes(LINE, flight_geography_half_width_m=fg, operational_volume_half_width_m=ov, buffer_m=1.0,
                     max_height_m=100.0, contingency_height_m=0.0)


def test_the_config_refuses_a_flight_geography_wider_than_the_operational_volume():
    from uastpr.config import ConfigError, validate_config

    with pytest.raises(ConfigError, match="sora.flight_geography_half_width_m.*12.*11"):
        validate_config({"sora": {"flight_geography_half_width_m": 12}})


def _document(tmp_path, routes):
    import geopandas as gpd

    vols = [v for geom, r in routes for v in _vols(geom, r)]
    frame = gpd.GeoSeries([v["geometry"] for v in vols], crs="EPSG:28992").to_crs("EPSG:4326")
    data = kml.sora_volumes_kml([{**v, "geometry": g} for v, g in zip(vols, frame)], "test: <ratio> & co")
    path = tmp_path / "sora_volumes.kml"
    path.write_bytes(data)
    return path, vols


@pytest.mark.parametrize("driver", ["LIBKML", "KML"])
def test_gdal_reads_a_folder_per_volume_with_the_routes_and_their_heights(tmp_path, driver):
    import geopandas as gpd
    import pyogrio

    path, vols = _document(tmp_path, [(LINE, "r1-1_d1"), (LOOP, "r1-1_d2")])
    assert kml.kml_errors(path.read_bytes()) == []
    layers = [name for name, _ in pyogrio.list_layers(path)] if driver == "LIBKML" else None
    if layers is not None:
        assert layers == list(kml.FOLDERS)
    for folder, key in zip(kml.FOLDERS, sora.VOLUMES):
        df = gpd.read_file(path, layer=folder, driver=driver, engine="pyogrio")
        assert list(df["Name"] if "Name" in df else df["name"]) == ["r1-1_d1", "r1-1_d2"]
        if driver == "LIBKML":                                     # ExtendedData as attributes
            assert set(df["volume"]) == {key}
            ceil = [v["ceiling_m"] for v in vols if v["volume"] == key]
            assert list(df["ceiling_m_agl"].astype(float)) == ceil
        want = [v["geometry"] for v in vols if v["volume"] == key]
        got = df.set_crs("EPSG:4326", allow_override=True).to_crs("EPSG:28992").geometry
        for g, w in zip(got, want):
            assert g.symmetric_difference(w).area < 0.01 * w.length     # 1e-7 degree coordinates: < 1 cm
            z = np.array(shapely.get_coordinates(g, include_z=True))[:, 2]
            top = next(v["ceiling_m"] for v in vols if v["volume"] == key)
            assert np.allclose(np.nan_to_num(z), top)              # at the ceiling; on the ground: 0
    loop_cv = gpd.read_file(path, layer=kml.FOLDERS[1], driver=driver, engine="pyogrio").geometry.iloc[1]
    assert len(loop_cv.interiors) == 1                             # the inner ring survives


def test_route_names_and_the_document_name_are_text_not_markup(tmp_path):
    path, _ = _document(tmp_path, [(LINE, "<Placemark>&x")])
    root = ET.fromstring(path.read_bytes())
    ns = {"k": kml.KML_NS}
    assert root.find("k:Document/k:name", ns).text == "test: <ratio> & co"
    names = [e.text for e in root.iterfind(".//k:Placemark/k:name", ns)]
    assert names == ["<Placemark>&x"] * 3
    assert len(root.findall(".//k:Placemark", ns)) == 3


def _broken(tmp_path, edit):
    path, _ = _document(tmp_path, [(LINE, "r")])
    root = ET.fromstring(path.read_bytes())
    edit(root, {"k": kml.KML_NS})
    return ET.tostring(root)


def _reverse_first_ring(root, ns):
    c = root.find(".//k:outerBoundaryIs/k:LinearRing/k:coordinates", ns)
    c.text = " ".join(reversed(c.text.split()))


def _open_first_ring(root, ns):
    c = root.find(".//k:outerBoundaryIs/k:LinearRing/k:coordinates", ns)
    c.text = " ".join(c.text.split()[:-1])


def _swap_name_and_geometry(root, ns):
    pm = root.find(".//k:Placemark", ns)
    name = pm.find("k:name", ns)
    pm.remove(name)
    pm.append(name)


def _bad_altitude_mode(root, ns):
    root.find(".//k:Polygon/k:altitudeMode", ns).text = "relativeToSeaFloorish"


def _latitude_out_of_range(root, ns):
    c = root.find(".//k:outerBoundaryIs/k:LinearRing/k:coordinates", ns)
    pts = c.text.split()
    lon, lat, *alt = pts[1].split(",")
    pts[1] = ",".join([lon, "91.0", *alt])
    c.text = " ".join(pts)


@pytest.mark.parametrize("edit, message", [
    (_reverse_first_ring, "clockwise, expected counter-clockwise"),
    (_open_first_ring, "not closed"),
    (_swap_name_and_geometry, "not in the KML 2.2 schema's order"),
    (_bad_altitude_mode, "altitudeMode 'relativeToSeaFloorish'"),
    (_latitude_out_of_range, "latitude in \\[-90, 90\\]"),
])
def test_the_checker_finds_each_broken_rule(tmp_path, edit, message):
    errs = kml.kml_errors(_broken(tmp_path, edit))
    assert errs and any(__import__("re").search(message, e) for e in errs), errs


def test_the_checker_refuses_another_namespace_and_bad_xml():
    assert "expected" in kml.kml_errors(b'<kml xmlns="http://earth.google.com/kml/2.0"><Document/></kml>')[0]
    assert kml.kml_errors(b"<kml")[0].startswith("not well-formed XML")
