"""The bad requests of bench/bad_input.py's battery, built from the documented input formats
(docs/service.md, docs/mechanism-format.md, docs/linkage-format.md)."""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

NAN = ("NaN", "Infinity", "-Infinity")  # the JSON parser's non-finite literals
MARK = "@@RAW@@"  # a string replaced, once encoded, by a raw JSON token

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FOURBAR = json.loads((EXAMPLES / "fourbar.json").read_text())
SLIDER_LINKAGE = json.loads((EXAMPLES / "linkages" / "slider_crank.json").read_text())
FIVEBAR_LINKAGE = json.loads((EXAMPLES / "linkages" / "fivebar.json").read_text())
SLIDER = {  # a real variable with a range, in the equation format
    "name": "slider",
    "variables": [
        {"name": "t", "kind": "angle", "role": "input"},
        {"name": "b", "kind": "angle", "role": "passive"},
        {"name": "s", "kind": "real", "range": [0, 4], "role": "output"},
    ],
    "equations": ["cos(t) + 2.5*cos(b) - s", "sin(t) + 2.5*sin(b)"],
}


@dataclass
class Request:
    """One bad request, what it should get, and the field its error should name."""

    name: str
    method: str = "POST"
    path: str = "/v1/jobs"
    body: bytes | None = None
    headers: dict[str, str] = field(default_factory=dict)
    expect: tuple[int, ...] = (422,)
    names: str = ""  # a part of the error's location (loc) that must appear, e.g. "sigma"
    auth: bool = True  # send the server's token (unless ``headers`` has another)


def encode(document: object) -> bytes:
    """JSON text (NaN and infinities as the parser's literals; MARK strings as raw tokens)."""
    text = json.dumps(document)
    return text.replace(f'"{MARK}', "").replace(f'{MARK}"', "").encode()


def raw(token: str) -> str:
    """A value written into the JSON text as ``token`` itself (e.g. ``1e999``)."""
    return f"{MARK}{token}{MARK}"


def job(mechanism: dict, **options: object) -> dict:
    """A request body."""
    return {"mechanism": mechanism, "options": options}


def changed(document: dict, path: tuple, value: object) -> dict:
    """A deep copy of ``document`` with the item at ``path`` set (or removed for ``DELETE``)."""
    copied = copy.deepcopy(document)
    target = copied
    for step in path[:-1]:
        target = target[step]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return copied


DELETE = object()


def post(name: str, document: object, names: str = "", expect: tuple[int, ...] = (422,)
         ) -> Request:
    """A POST /v1/jobs of ``document``."""
    return Request(name, body=encode(document), names=names, expect=expect)


def mech(name: str, base: dict, path: tuple, value: object, names: str = "") -> Request:
    """A POST of ``base`` with one change at ``path`` (``names`` defaults to its last key)."""
    where = names or next((str(p) for p in reversed(path) if isinstance(p, str)), "mechanism")
    return post(name, job(changed(base, path, value), sigma=0.3), where)


def malformed() -> Iterator[Request]:
    """Bodies that are not the JSON of an object."""
    good = encode(job(FOURBAR))
    texts = {"empty body": b"", "truncated": good[:-5], "trailing comma": good[:-1] + b",}",
             "single quotes": good.replace(b'"', b"'"), "not JSON": b"hello",
             "null": b"null", "a list": b"[]", "a number": b"123", "a string": b'"job"',
             "invalid UTF-8": b'{"mechanism": "\xff\xfe"}',
             "lone surrogate": b'{"mechanism": "\\ud800"}',
             "deep nesting": b"[" * 100_000 + b"]" * 100_000,
             "deep object nesting": b'{"a":' * 20_000 + b"1" + b"}" * 20_000,
             "huge number": b'{"mechanism": {}, "options": {"sigma": 1' + b"0" * 5000 + b"}}",
             "BOM": b"\xef\xbb\xbf" + good}
    for name, body in texts.items():
        yield Request(f"malformed: {name}", body=body, expect=(400, 422))
    yield Request("malformed: form-encoded", body=b"mechanism=x&options=y", expect=(400, 422),
                  headers={"content-type": "application/x-www-form-urlencoded"})
    yield Request("malformed: text/plain JSON", body=good, headers={"content-type": "text/plain"},
                  expect=(202, 415, 422))


def wrong_types() -> Iterator[Request]:
    """Fields of the wrong JSON type."""
    for value in ([], "fourbar", 3, None):
        yield post(f"type: mechanism = {value!r}", {"mechanism": value}, "mechanism")
    for value in ([], "fast"):
        yield post(f"type: options = {value!r}", {"mechanism": FOURBAR, "options": value},
                   "options")
    for key, values in {"sigma": ("0.1x", True, [0.1], {"v": 1}, None),
                        "classify": ("yes", 2),
                        "max_boxes": (1.5, "ten", True),
                        "max_seconds": ("soon",),
                        "refine_floor": ("fine",)}.items():
        for value in values:
            yield post(f"type: options.{key} = {value!r}", job(FOURBAR, **{key: value}), key)
    for path, value in {("variables",): {"t1": "angle"}, ("equations",): "cos(t1)",
                        ("variables", 0): "t1", ("variables", 0, "name"): 7,
                        ("variables", 0, "kind"): "integer", ("variables", 0, "role"): "driver",
                        ("equations", 0): 5, ("name",): ["fourbar"]}.items():
        yield mech(f"type: {'.'.join(map(str, path))} = {value!r}", FOURBAR, path, value)
    for value in ("0..4", [0], [0, 4, 8], [4, 0], [1, 1]):
        yield mech(f"type: real range = {value!r}", SLIDER, ("variables", 2, "range"), value,
                   "range")


def missing() -> Iterator[Request]:
    """Required fields left out."""
    yield post("missing: everything", {}, "mechanism")
    yield post("missing: mechanism", {"options": {"sigma": 0.1}}, "mechanism")
    yield post("missing: mechanism is empty", job({}), "mechanism")
    for path in (("variables",), ("equations",), ("variables", 0, "name"),
                 ("variables", 2, "range")):
        yield mech(f"missing: {'.'.join(map(str, path))}", SLIDER, path, DELETE)
    yield mech("missing: variables empty", FOURBAR, ("variables",), [], "variables")
    yield mech("missing: equations empty", FOURBAR, ("equations",), [], "equations")
    for path in (("bodies",), ("joints",), ("output",), ("joints", 0, "type"),
                 ("joints", 3, "range")):
        yield mech(f"missing: linkage {'.'.join(map(str, path))}", SLIDER_LINKAGE, path,
                   DELETE)


def non_finite() -> Iterator[Request]:
    """NaN, Infinity and -Infinity (and 1e999, which parses as infinity) in every float place."""
    places = {
        "options.sigma": lambda v: job(FOURBAR, sigma=v),
        "options.max_seconds": lambda v: job(FOURBAR, max_seconds=v),
        "options.refine_floor": lambda v: job(FOURBAR, refine_floor=v),
        "options.max_boxes": lambda v: job(FOURBAR, max_boxes=v),
        "variables[2].range[0]": lambda v: job(changed(SLIDER, ("variables", 2, "range", 0), v)),
        "variables[2].range[1]": lambda v: job(changed(SLIDER, ("variables", 2, "range", 1), v)),
        "variables[2].value": lambda v: job(changed(changed(SLIDER, ("variables", 2, "range"),
                                                            DELETE), ("variables", 2, "value"),
                                                    v)),
        "variables[0].value": lambda v: job(changed(FOURBAR, ("variables", 0, "value"), v)),
        "variables[0].range[1]": lambda v: job(changed(FOURBAR, ("variables", 0, "range"),
                                                       [0, v])),
        "bodies[1].points.B[0]": lambda v: job(changed(SLIDER_LINKAGE,
                                                       ("bodies", 1, "points", "B", 0), v)),
        "joints[0].at[1][0]": lambda v: job(changed(SLIDER_LINKAGE, ("joints", 0, "at", 1, 0),
                                                    v)),
        "joints[3].axis[0]": lambda v: job(changed(SLIDER_LINKAGE, ("joints", 3, "axis", 0), v)),
        "joints[3].range[1]": lambda v: job(changed(SLIDER_LINKAGE, ("joints", 3, "range", 1),
                                                    v)),
        "joints[0].value": lambda v: job(changed(SLIDER_LINKAGE, ("joints", 0, "value"), v)),
        "output.ranges.x[1]": lambda v: job(changed(FIVEBAR_LINKAGE, ("output", "ranges"),
                                                    {"x": [0, v]})),
        "output.values.x": lambda v: job(changed(FIVEBAR_LINKAGE, ("output", "values"),
                                                 {"x": v})),
    }
    for place, build in places.items():
        names = place.split("[")[0].split(".")[-1]
        for token in NAN:
            yield post(f"non-finite: {place} = {token}", build(raw(token)), names)
        if place in ("options.sigma", "variables[2].range[1]"):
            yield post(f"non-finite: {place} = 1e999", build(raw("1e999")), names)
    for text in ("1e999", "-1e999", "1e999 - 1e999"):
        yield mech(f"non-finite: range expression {text!r}", SLIDER, ("variables", 2, "range"),
                   [0, text], "range")
        yield mech(f"non-finite: in an equation {text!r}", FOURBAR, ("equations", 1),
                   f"2*sin(t1) + 4*sin(t2) = ({text})*sin(t3)", "equations")


def limits() -> Iterator[Request]:
    """Numbers out of their documented bounds: sigma, refine_floor, limits, ranges."""
    for value in (0, -0.0, -0.1, 1e-7, 1e-320, 1e4, 1e300):
        yield post(f"bound: sigma = {value!r}", job(FOURBAR, sigma=value), "sigma")
    for value in (0, -1.0, 1e-300, 1e9):
        yield post(f"bound: refine_floor = {value!r}", job(FOURBAR, refine_floor=value),
                   "refine_floor")
    for key, value in (("max_seconds", 0), ("max_boxes", 0), ("max_boxes", 10**30),
                       ("max_seconds", 1e12)):
        yield post(f"bound: {key} = {value!r}", job(FOURBAR, **{key: value}), key)
    for value in ([-1e10, 1e10], [-1e7, 1e7], [0, 1e300], [-1e308, 1e308], [0, 1000001],
                  [-1e6 - 1, 0]):
        yield mech(f"bound: real range {value!r}", SLIDER, ("variables", 2, "range"), value,
                   "range")
    yield mech("bound: angle range over one turn", FOURBAR, ("variables", 0, "range"),
               [-4, 4], "range")
    yield mech("bound: angle value 4", FOURBAR, ("variables", 0, "value"), 4, "value")
    yield mech("bound: linkage P range 1e10", SLIDER_LINKAGE, ("joints", 3, "range"),
               [0, 1e10], "range")
    yield mech("bound: linkage point 1e12", SLIDER_LINKAGE, ("bodies", 1, "points", "B"),
               [1e12, 0], "mechanism")


def equations() -> Iterator[Request]:
    """Equations outside the documented grammar or its limits."""
    bad = {"syntax": "2*cos(t1) +", "unknown name": "2*cos(t1) + q", "unknown function":
           "tan(t1)", "angle outside cos": "t1 + 1", "division by a variable": "1/cos(t1)",
           "division by zero": "cos(t1)/0", "float exponent": "cos(t1)**0.5",
           "exponent 7": "cos(t1)**7", "code": "__import__('os').system('true')",
           "two equals": "cos(t1) = 1 = 2", "empty": "", "too long":
           " + ".join(["cos(t1)"] * 400), "too deep": "cos(t1)*(1 + " * 40 + "1" + ")" * 40,
           "degree 13": "*".join(["cos(t1)"] * 13), "huge multiple": "cos(100*t1)"}
    for name, text in bad.items():
        yield mech(f"equation: {name}", FOURBAR, ("equations", 1), text, "equations")
    yield mech("equation: velocity rows of the wrong shape", FOURBAR, ("velocity",),
               {"columns": ["t1", "t2", "t3"], "rows": [["1", "2"]]}, "velocity")
    yield mech("equation: 65 equations", FOURBAR, ("equations",), ["cos(t1)"] * 65,
               "equations")


def unknown_fields() -> Iterator[Request]:
    """Fields no format knows (a typo must be reported, not ignored)."""
    yield post("unknown: top level", {**job(FOURBAR), "priority": 1}, "priority")
    yield post("unknown: option", job(FOURBAR, sigma=0.2, sigmaa=0.1), "sigmaa")
    yield mech("unknown: mechanism field", FOURBAR, ("rnage",), [0, 1], "rnage")
    yield mech("unknown: variable field", SLIDER, ("variables", 2, "rnage"), [0, 1], "rnage")
    yield mech("unknown: format", FOURBAR, ("format",), "urdf", "format")
    yield mech("unknown: linkage field", SLIDER_LINKAGE, ("gravity",), 9.8, "gravity")
    yield mech("unknown: joint field", SLIDER_LINKAGE, ("joints", 0, "torque"), 1, "torque")
    yield mech("unknown: body field", SLIDER_LINKAGE, ("bodies", 0, "mass"), 1, "mass")


def linkage() -> Iterator[Request]:
    """Linkage documents that break its rules."""
    base = SLIDER_LINKAGE
    for path, value, names in (
        (("space",), "4d", "space"), (("bodies",), [], "bodies"),
        (("bodies", 0, "name"), "base", "bodies"), (("bodies", 1, "name"), "ground", "bodies"),
        (("bodies", 1, "name"), "1crank", "name"),
        (("bodies", 1, "points", "B"), [1, 0, 0], "points"),
        (("bodies", 1, "points"), [[1, 0]], "points"),
        (("joints",), [], "joints"), (("joints", 0, "type"), "X", "type"),
        (("joints", 0, "type"), "S", "type"), (("joints", 0, "bodies"), ["ground", "ground"],
                                               "bodies"),
        (("joints", 0, "bodies"), ["ground", "nowhere"], "bodies"),
        (("joints", 0, "at"), ["Q", [0, 0]], "at"),
        (("joints", 3, "axis"), [0, 0], "axis"), (("joints", 3, "axis"), [1, 0, 0], "axis"),
        (("joints", 0, "unit"), "grad", "unit"), (("joints", 0, "actuated"), "yes", "actuated"),
        (("joints", 1, "name"), "t", "joints"), (("output",), {"joints": ["t"]}, "output"),
        (("output",), {"joints": ["nope"]}, "output"), (("output",), {"body": "nope"},
                                                         "output"),
        (("output",), {"joints": ["s", "b"]}, "output"),
        (("joints", 0, "actuated"), False, "mechanism"),
        (("joints", 3, "range"), [4, 0], "range"),
        (("joints", 0, "value"), "pi/0", "value"),
    ):
        yield mech(f"linkage: {'.'.join(map(str, path))} = {json.dumps(value)[:40]}", base,
                   path, value, names)
    yield mech("linkage: too many bodies", base, ("bodies",),
               [{"name": "ground"}] + [{"name": f"b{i}"} for i in range(40)], "bodies")
    yield mech("linkage: does not assemble", base, ("joints", 3, "range"), [10, 20],
               "mechanism")
    yield mech("linkage: sphere with planar points", base, ("space",), "sphere", "bodies")


def job_ids(job_id: str) -> Iterator[Request]:
    """Ids that name no job (malformed, sub-key suffixes of a real job, unknown) on every
    route that takes one, and bad query parameters."""
    ids = [f"{job_id}:{suffix}" for suffix in ("tally", "order", "boxes", "running", "ranked",
                                               "task:forward.0", "lease:forward.0",
                                               "idx:source:inverse")]
    ids += ["A" * 22, "*" * 22, "%2e%2e", job_id[:-1], job_id + "x", "%00" * 22,
            "x" * 10_000, "é" * 22, "%3F" * 22]
    routes = ("", "/result", "/boxes", "/view")
    for k, bad in enumerate(ids):
        route = routes[k % len(routes)]
        yield Request(f"job id: GET {bad[:40]}{route}", "GET", f"/v1/jobs/{bad}{route}",
                      expect=(404,))
    for bad in (ids[0], ids[1], "*", "x" * 10_000):
        yield Request(f"job id: DELETE {bad[:40]}", "DELETE", f"/v1/jobs/{bad}", expect=(404,))
    boxes = f"/v1/jobs/{job_id}/boxes"
    for query, names in (("limit=0", "limit"), ("limit=-1", "limit"), ("limit=1001", "limit"),
                         ("limit=x", "limit"), ("candidate=XX", "candidate"),
                         ("confirmed=RI,XX", "confirmed"), ("cursor=%ff%fe", "cursor"),
                         ("source=sideways", "source")):
        yield Request(f"query: boxes?{query[:40]}", "GET", f"{boxes}?{query}",
                      expect=(200, 400, 422), names=names)
    for query in ("limit=0", "limit=100000", "limit=abc"):
        yield Request(f"query: jobs?{query}", "GET", f"/v1/jobs?{query}", names="limit")


def sizes() -> Iterator[Request]:
    """Bodies over the size limit (default 1 MiB)."""
    padding = {"mechanism": {**FOURBAR, "description": "x" * 1_100_000}}
    yield Request("size: 1.1 MB description", body=encode(padding), expect=(413,))
    yield Request("size: 8 MB", body=b"[" + b"0," * 4_000_000 + b"0]", expect=(413,))
    yield Request("size: 1.1 MB of whitespace", body=b" " * 1_100_000 + encode(job(FOURBAR)),
                  expect=(413,))
    yield Request("size: 1.1 MB equations", body=encode(job(changed(
        FOURBAR, ("equations",), ["cos(t1)" * 1000] * 160))), expect=(413,))


def tokens(token: str) -> Iterator[Request]:
    """Requests without the server's bearer token, or with a wrong one."""
    body = encode(job(FOURBAR))
    for name, value in (("none", None), ("wrong", "Bearer nope"), ("scheme only", "Bearer"),
                        ("basic", "Basic " + token), ("no scheme", token),
                        ("longer", f"Bearer {token}x")):
        headers = {"authorization": value} if value else {}
        yield Request(f"token: {name} (POST)", body=body, headers=headers, expect=(401, 403),
                      auth=False)
    for name, value in (("none", None), ("wrong", "Bearer nope")):
        headers = {"authorization": value} if value else {}
        yield Request(f"token: {name} (GET list)", "GET", "/v1/jobs", headers=headers,
                      expect=(401, 403), auth=False)


def battery(job_id: str, token: str) -> list[Request]:
    """Every bad request; ``job_id`` is a real job's (for sub-key suffixes)."""
    return [*malformed(), *wrong_types(), *missing(), *non_finite(), *limits(), *equations(),
            *unknown_fields(), *linkage(), *job_ids(job_id), *sizes(), *tokens(token)]
