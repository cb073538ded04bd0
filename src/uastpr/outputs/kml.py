"""SORA volumes out: an operation's flight geography, contingency volume and ground-risk buffer
as one OGC KML 2.2 document, the file the authorities take them in.

Germany's LBA asks an operator applying for a SORA-based authorisation for a .kml file "nach
LBA-Standard" showing the flight geography, the contingency volume and the ground-risk buffer
(uas-betrieb.bund.de, applications in the specific category; the template itself was not
available here), the UK CAA for the volumes as KML/KMZ, each volume a separate element.  The
document written here (:func:`sora_volumes_kml`) holds one ``Folder`` per volume, named as SORA
names them (:data:`FOLDERS`: "Flight Geography", "Contingency Volume", "Ground Risk Buffer"),
and in each one ``Placemark`` per route, named by the route id, with the route's polygon:

* the flight geography and the contingency volume as extruded polygons at their ceiling above
  ground (``altitudeMode`` ``relativeToGround``, ``extrude`` 1: walls down to the ground), so a
  3D viewer shows the volume;
* the ground-risk buffer on the ground (``clampToGround``, ``tessellate`` 1);
* ``ExtendedData`` with the route, the volume, its lateral half-width from the route and its
  floor and ceiling (m above ground), which GIS readers (GDAL's LIBKML and KML drivers, and so
  QGIS) read as attributes.

Coordinates are WGS 84 longitude, latitude (and height), outer rings counter-clockwise and
inner rings clockwise as the KML reference asks.  :func:`kml_errors` checks a document against
the rules of the KML 2.2 standard (OGC 07-147r2) that the writer must keep: the namespace, the
order of a Placemark's and a Polygon's children, closed rings of at least four positions, valid
longitudes, latitudes and altitude modes.  All text (route ids, names) goes in as XML text,
escaped by :mod:`xml.etree.ElementTree`, never as markup.

This module knows nothing of Snakemake; :func:`uastpr.stages.sora.assess_he_sora` and
:func:`uastpr.stages.sora.assess_operation_sora` write the files.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping

import shapely
from shapely.geometry.polygon import orient

from ..studies.sora import VOLUMES

#: The KML 2.2 namespace (OGC 07-147r2).
KML_NS = "http://www.opengis.net/kml/2.2"
#: The folder of each SORA volume, in the order of :data:`uastpr.studies.sora.VOLUMES`.
FOLDERS = ("Flight Geography", "Contingency Volume", "Ground Risk Buffer")
#: Line and fill colours (KML aabbggrr) per volume: green, amber, red, as the SORA figures draw them.
_COLOURS = (("ff1e9e1e", "401e9e1e"), ("ff00a5ff", "3000a5ff"), ("ff2020d0", "202020d0"))
#: The ExtendedData fields of each placemark, in order.
FIELDS = ("route", "volume", "half_width_m", "floor_m_agl", "ceiling_m_agl")
#: Decimal places of the coordinates: 1e-7 degrees, about 1 cm.
_DECIMALS = 7
ALTITUDE_MODES = ("clampToGround", "relativeToGround", "absolute")

ET.register_namespace("", KML_NS)


def _q(tag: str) -> str:
    return f"{{{KML_NS}}}{tag}"


def _sub(parent, tag: str, text: str | None = None):
    el = ET.SubElement(parent, _q(tag))
    if text is not None:
        el.text = text
    return el


def _coords(ring, height: float | None) -> str:
    xy = list(ring.coords)
    if height is None:
        return " ".join(f"{x:.{_DECIMALS}f},{y:.{_DECIMALS}f}" for x, y, *_ in xy)
    return " ".join(f"{x:.{_DECIMALS}f},{y:.{_DECIMALS}f},{height:.2f}" for x, y, *_ in xy)


def _polygon(parent, poly, height: float | None) -> None:
    poly = orient(poly, sign=1.0)  # exterior counter-clockwise, interiors clockwise
    el = _sub(parent, "Polygon")
    if height is None:
        _sub(el, "tessellate", "1")
        _sub(el, "altitudeMode", "clampToGround")
    else:
        _sub(el, "extrude", "1")
        _sub(el, "altitudeMode", "relativeToGround")
    _sub(_sub(_sub(el, "outerBoundaryIs"), "LinearRing"), "coordinates", _coords(poly.exterior, height))
    for ring in poly.interiors:
        _sub(_sub(_sub(el, "innerBoundaryIs"), "LinearRing"), "coordinates", _coords(ring, height))


def _geometry(parent, geom, height: float | None) -> None:
    polys = list(geom.geoms) if isinstance(geom, shapely.MultiPolygon) else [geom]
    if not all(isinstance(p, shapely.Polygon) and not p.is_empty for p in polys):
        raise ValueError(f"a SORA volume must be a (multi)polygon, got {geom.geom_type}")
    if len(polys) == 1:
        _polygon(parent, polys[0], height)
        return
    multi = _sub(parent, "MultiGeometry")
    for p in polys:
        _polygon(multi, p, height)


def _value(v) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def sora_volumes_kml(volumes: Iterable[Mapping], name: str) -> bytes:
    """The KML document (UTF-8 bytes) of SORA volumes: ``volumes`` one mapping per (route,
    volume) with ``route`` (its id), ``volume`` (one of :data:`uastpr.studies.sora.VOLUMES`),
    ``geometry`` (a shapely (multi)polygon in WGS 84 lon/lat), ``half_width_m``, ``floor_m``
    and ``ceiling_m`` (above ground; a ceiling of 0 puts the polygon on the ground); ``name``:
    the document's name.  One folder per volume (:data:`FOLDERS`), the routes in the given order."""
    volumes = list(volumes)
    root = ET.Element(_q("kml"))
    doc = _sub(root, "Document")
    _sub(doc, "name", name)
    _sub(doc, "open", "1")
    for key, (line, fill) in zip(VOLUMES, _COLOURS):
        style = _sub(doc, "Style")
        style.set("id", key.replace(" ", "_"))
        ls = _sub(style, "LineStyle")
        _sub(ls, "color", line)
        _sub(ls, "width", "2")
        _sub(_sub(style, "PolyStyle"), "color", fill)
    for key, folder_name in zip(VOLUMES, FOLDERS):
        folder = _sub(doc, "Folder")
        _sub(folder, "name", folder_name)
        for v in volumes:
            if v["volume"] not in VOLUMES:
                raise ValueError(f"route {v['route']}: volume '{v['volume']}' is not one of {', '.join(VOLUMES)}")
            if v["volume"] != key:
                continue
            pm = _sub(folder, "Placemark")
            _sub(pm, "name", str(v["route"]))
            _sub(pm, "styleUrl", "#" + key.replace(" ", "_"))
            data = _sub(pm, "ExtendedData")
            values = (v["route"], v["volume"], float(v["half_width_m"]), float(v["floor_m"]), float(v["ceiling_m"]))
            for field, value in zip(FIELDS, values):
                d = _sub(data, "Data")
                d.set("name", field)
                _sub(d, "value", _value(value))
            ceiling = float(v["ceiling_m"])
            _geometry(pm, v["geometry"], ceiling if ceiling > 0 else None)
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


# ----------------------------------------------------------------------------- checks

#: The children of a Placemark and a Polygon that the writer uses, in the order of the KML 2.2
#: schema (kml:AbstractFeatureGroup: name before styleUrl before ExtendedData, then the geometry;
#: kml:PolygonType: extrude, tessellate, altitudeMode, outerBoundaryIs, innerBoundaryIs).
_PLACEMARK_ORDER = ("name", "visibility", "open", "description", "styleUrl", "ExtendedData", "Polygon",
                    "MultiGeometry")
_POLYGON_ORDER = ("extrude", "tessellate", "altitudeMode", "outerBoundaryIs", "innerBoundaryIs")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _order_errors(el, order, where: str) -> list[str]:
    names = [_local(c.tag) for c in el]
    unknown = [n for n in names if n not in order]
    if unknown:
        return [f"{where}: unexpected element(s) {unknown}"]
    idx = [order.index(n) for n in names]
    return [] if idx == sorted(idx) else [f"{where}: children {names} are not in the KML 2.2 schema's order"]


def _ring_errors(coords: str, where: str, ccw: bool) -> list[str]:
    errs = []
    pts = []
    for tup in coords.split():
        parts = tup.split(",")
        if len(parts) not in (2, 3):
            return [f"{where}: coordinate tuple '{tup}' is not lon,lat[,alt]"]
        try:
            pts.append(tuple(float(p) for p in parts))
        except ValueError:
            return [f"{where}: coordinate tuple '{tup}' is not numeric"]
    if len(pts) < 4:
        errs.append(f"{where}: a LinearRing needs at least 4 positions, got {len(pts)}")
    elif pts[0] != pts[-1]:
        errs.append(f"{where}: the LinearRing is not closed (first {pts[0]}, last {pts[-1]})")
    for p in pts:
        if not (-180.0 <= p[0] <= 180.0 and -90.0 <= p[1] <= 90.0) or not all(math.isfinite(c) for c in p):
            errs.append(f"{where}: position {p} is not a longitude in [-180, 180] and a latitude in [-90, 90]")
            break
    if len(pts) >= 4 and not errs:
        area2 = sum(x0 * y1 - x1 * y0 for (x0, y0, *_), (x1, y1, *_) in zip(pts, pts[1:]))
        if (area2 > 0) != ccw:
            errs.append(f"{where}: ring is {'clockwise' if area2 < 0 else 'counter-clockwise'}, expected "
                        f"{'counter-clockwise' if ccw else 'clockwise'}")
    return errs


def kml_errors(data: bytes | str) -> list[str]:
    """What breaks the KML 2.2 rules (OGC 07-147r2) in a document as :func:`sora_volumes_kml`
    writes it: root ``kml`` in the KML namespace holding one ``Document``; every Placemark's and
    Polygon's children in the schema's order; an ``altitudeMode`` of the standard's three; every
    LinearRing closed, of at least 4 positions, within the longitude and latitude ranges, outer
    rings counter-clockwise and inner rings clockwise.  Empty when the document keeps them."""
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        return [f"not well-formed XML: {exc}"]
    if root.tag != _q("kml"):
        return [f"root element is {root.tag}, expected {{{KML_NS}}}kml"]
    errs = []
    docs = [c for c in root if c.tag == _q("Document")]
    if len(docs) != 1 or len(root) != 1:
        errs.append("the kml element must hold exactly one Document")
    for i, pm in enumerate(root.iter(_q("Placemark"))):
        name = pm.findtext(_q("name"), default=f"#{i}")
        errs += _order_errors(pm, _PLACEMARK_ORDER, f"Placemark '{name}'")
        for poly in pm.iter(_q("Polygon")):
            errs += _order_errors(poly, _POLYGON_ORDER, f"Placemark '{name}' Polygon")
            mode = poly.findtext(_q("altitudeMode"), default="clampToGround")
            if mode not in ALTITUDE_MODES:
                errs.append(f"Placemark '{name}': altitudeMode '{mode}' is not one of {ALTITUDE_MODES}")
            for boundary, ccw in (("outerBoundaryIs", True), ("innerBoundaryIs", False)):
                for b in poly.findall(_q(boundary)):
                    text = b.findtext(f"{_q('LinearRing')}/{_q('coordinates')}")
                    if text is None:
                        errs.append(f"Placemark '{name}': {boundary} without LinearRing coordinates")
                        continue
                    errs += _ring_errors(text, f"Placemark '{name}' {boundary}", ccw)
    return errs
