"""The HTTP contract without workers: validation, errors, auth, limits, OpenAPI."""

from __future__ import annotations

import http.client
import json
from urllib.parse import urlsplit

import pytest
from fastapi.testclient import TestClient
from service_support import free_port, mechanism, served, submit

from jobs.schema import BoxRecord, Outcome
from service.app import create_app
from service.views import joined, status_of


def detail(response) -> list[dict]:
    """The pydantic-shaped error list of a 422 answer."""
    assert response.status_code == 422, response.text
    return response.json()["detail"]


def test_accepted_job_is_queued_with_location(client):
    response = client.post("/v1/jobs", json={"mechanism": mechanism("fourbar")})
    assert response.status_code == 202
    body = response.json()
    assert body["status"] == "queued" and len(body["id"]) >= 20
    assert response.headers["location"] == f"/v1/jobs/{body['id']}"
    assert client.get(response.headers["location"]).json()["options"]["sigma"] == 0.1


def test_malformed_json_is_422(client):
    response = client.post("/v1/jobs", content=b'{"mechanism": {', headers={
        "content-type": "application/json"})
    [error] = detail(response)
    assert error["type"] == "json_invalid" and error["loc"][0] == "body"


@pytest.mark.parametrize(("body", "loc"), [
    ({}, ["body", "mechanism"]),
    ({"mechanism": [1, 2]}, ["body", "mechanism"]),
    ({"mechanism": {}, "colour": "red"}, ["body", "colour"]),
    ({"mechanism": {}, "options": {"sigma": "wide"}}, ["body", "options", "sigma"]),
    ({"mechanism": {}, "options": {"max_boxes": 0}}, ["body", "options", "max_boxes"]),
])
def test_schema_violations_name_the_field(client, body, loc):
    assert [e["loc"] for e in detail(client.post("/v1/jobs", json=body))] == [loc]


@pytest.mark.parametrize("sigma", [0, -0.1, 1e-7, 1001])
def test_sigma_must_be_within_its_bounds(client, sigma):
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                                   "options": {"sigma": sigma}}))
    assert error["loc"] == ["body", "options", "sigma"] and "than or equal to" in error["msg"]


@pytest.mark.parametrize(("options", "field"), [
    ({"sigma": True}, "sigma"),
    ({"sigma": "0.1"}, "sigma"),
    ({"classify": "yes"}, "classify"),
    ({"classify": 1}, "classify"),
    ({"max_boxes": True}, "max_boxes"),
    ({"max_boxes": 5.0}, "max_boxes"),
    ({"max_seconds": "10"}, "max_seconds"),
    ({"refine_floor": True}, "refine_floor"),
])
def test_options_are_not_coerced_from_other_types(client, options, field):
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                                   "options": options}))
    assert error["loc"] == ["body", "options", field]


def test_an_integer_is_a_float_option(client):
    job_id = submit(client, mechanism("fourbar"), sigma=1, max_seconds=60)
    options = client.get(f"/v1/jobs/{job_id}").json()["options"]
    assert (options["sigma"], options["max_seconds"]) == (1.0, 60.0)


def post_raw(client, text: str):
    """POST a request body given as JSON text (which may hold NaN and Infinity)."""
    return client.post("/v1/jobs", content=text.encode(),
                       headers={"content-type": "application/json"})


@pytest.mark.parametrize(("options", "field"), [
    ('{"sigma": NaN}', "sigma"),
    ('{"sigma": Infinity}', "sigma"),
    ('{"sigma": 1e999}', "sigma"),
    ('{"sigma": 1e-320}', "sigma"),
    ('{"max_seconds": -Infinity}', "max_seconds"),
    ('{"max_seconds": NaN}', "max_seconds"),
    ('{"refine_floor": 1e-300}', "refine_floor"),
    ('{"max_boxes": NaN}', "max_boxes"),
])
def test_non_finite_or_out_of_range_options_are_422_naming_the_field(client, options, field):
    mech = json.dumps(mechanism("fourbar"))
    response = post_raw(client, f'{{"mechanism": {mech}, "options": {options}}}')
    [error] = detail(response)
    assert error["loc"] == ["body", "options", field]
    assert response.headers["content-type"] == "application/json"
    json.loads(response.text)  # strict JSON: no NaN or Infinity in the answer


def test_nan_in_the_mechanism_is_422(client):
    mech = json.dumps(mechanism("fourbar")).replace('"role": "output"',
                                                    '"role": "output", "range": [NaN, 1]')
    [error] = detail(post_raw(client, f'{{"mechanism": {mech}}}'))
    assert error["loc"][:3] == ["body", "mechanism", "variables"]


@pytest.mark.parametrize(("body", "loc"), [
    (b'{"mechanism": "\\ud800"}', ["body", "mechanism"]),
    (b'{"mechanism": {}, "options": {"sigma": "\\udfff"}}', ["body", "options", "sigma"]),
    (b'{"mechanism": {}, "\\ud800": 1}', ["body"]),  # an unreadable key
])
def test_a_lone_surrogate_is_422_and_the_connection_lives_on(service_settings, body, loc):
    with served(create_app(service_settings)) as url:
        connection = http.client.HTTPConnection(urlsplit(url).netloc, timeout=10)
        connection.request("POST", "/v1/jobs", body=body,
                           headers={"content-type": "application/json"})
        answer = connection.getresponse()
        [error] = json.loads(answer.read())["detail"]
        assert answer.status == 422 and error["loc"] == loc
        sock = connection.sock
        connection.request("GET", "/healthz")  # the same keep-alive connection
        assert connection.getresponse().status == 200 and connection.sock is sock
        connection.close()


def test_server_limits_are_the_default_and_the_maximum(client, service_settings):
    job_id = submit(client, mechanism("fourbar"), sigma=0.2)
    options = client.get(f"/v1/jobs/{job_id}").json()["options"]
    assert options["max_seconds"] == service_settings.max_seconds
    assert options["max_boxes"] == service_settings.max_boxes
    too_long = {"max_seconds": service_settings.max_seconds + 1,
                "max_boxes": service_settings.max_boxes + 1}
    errors = detail(client.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                                  "options": too_long}))
    assert [e["loc"] for e in errors] == [["body", "options", "max_seconds"],
                                          ["body", "options", "max_boxes"]]
    assert "SINGMAP_MAX_SECONDS" in errors[0]["msg"]


@pytest.mark.parametrize("max_boxes", [100, 3])
def test_max_boxes_is_dealt_to_the_first_tasks(client, max_boxes):
    job_id = submit(client, mechanism("fourbar"), sigma=0.05, max_boxes=max_boxes)
    store = client.app.state.store
    tasks = [store.task(job_id, source) for source in ("forward", "inverse")]
    assert [t["kind"] for t in tasks] == ["prepave", "prepave"]
    budgets = [int(t["budget"]) for t in tasks]
    assert sum(budgets) == max_boxes and max(budgets) - min(budgets) <= 1


@pytest.mark.parametrize("bound", [1e10, -2e6])
def test_huge_real_range_is_422_naming_the_variable(client, bound):
    mech = mechanism("planar_2dof")
    k = next(i for i, v in enumerate(mech["variables"]) if v["kind"] == "real")
    mech["variables"][k]["range"] = [-abs(bound), abs(bound)] if bound < 0 else [0, bound]
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mech}))
    assert error["loc"] == ["body", "mechanism", "variables", k, "range"]
    assert "at most 1e+06" in error["msg"]


def test_bad_equation_names_its_index(client):
    mech = mechanism("fourbar")
    mech["equations"][1] = "2*sin(t1) + 4*sin(t2) = 3*sin(t9)"
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mech}))
    assert error["loc"] == ["body", "mechanism", "equations", 1]
    assert "t9" in error["msg"] and error["type"] == "mechanism_error"


def test_mechanism_schema_error_inside_the_mechanism(client):
    mech = mechanism("fourbar")
    mech["variables"][2]["range"] = [1.0, -1.0]
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mech}))
    assert error["loc"] == ["body", "mechanism", "variables", 2, "range"]
    assert "inverted" in error["msg"]


def test_mechanism_without_roles_has_no_singularities_to_find(client):
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mechanism("viviani")}))
    assert error["loc"][:3] == ["body", "mechanism", "variables"] and "roles" in error["msg"]


def test_unknown_job_is_404(client):
    for method, path in [("get", ""), ("get", "/boxes"), ("get", "/result"), ("delete", "")]:
        response = client.request(method, f"/v1/jobs/nope{path}")
        assert response.status_code == 404, (method, path)
        assert "nope" in response.json()["detail"]


@pytest.mark.parametrize("suffix", [":tally", ":order", ":boxes", ":running", ":task:forward"])
def test_a_malformed_job_id_is_404_and_reads_no_sub_key(client, suffix):
    store = client.app.state.store
    job_id = submit(client, mechanism("arm2r"), sigma=0.5)
    assert store.claim(job_id, "inverse", "tok") == "running"
    record = BoxRecord("k", json.dumps({"source": "inverse"}), (), "inverse", ("source inverse",))
    assert store.commit(job_id, "inverse", "tok", Outcome(records=[record]))
    assert store.claim(job_id, "forward", "tok") == "running"  # every sub-key exists now
    for path in ("", "/boxes", "/result"):
        response = client.get(f"/v1/jobs/{job_id}{suffix}{path}")
        assert response.status_code == 404, (path, response.text)
    assert client.delete(f"/v1/jobs/{job_id}{suffix}").status_code == 404
    assert client.get(f"/v1/jobs/{job_id}").json()["status"] == "solving"


def test_body_over_the_limit_is_413(redis_url, service_settings):
    small = TestClient(create_app(service_settings.model_copy(update={"max_body_bytes": 2000})))
    mech = mechanism("fourbar")
    mech["description"] = "x" * 3000
    response = small.post("/v1/jobs", json={"mechanism": mech})
    assert response.status_code == 413 and "2000 bytes" in response.json()["detail"]
    assert small.post("/v1/jobs", json={"mechanism": mechanism("fourbar")}).status_code == 202


def test_token_is_required_on_v1_when_set(service_settings):
    secured = TestClient(create_app(service_settings.model_copy(update={"api_token": "s3cret"})))
    missing = secured.get("/v1/jobs")
    assert missing.status_code == 401 and "missing bearer token" in missing.json()["detail"]
    assert missing.headers["www-authenticate"] == "Bearer"
    wrong = secured.get("/v1/jobs", headers={"Authorization": "Bearer guess"})
    assert wrong.status_code == 401 and "invalid bearer token" in wrong.json()["detail"]
    ok = secured.get("/v1/jobs", headers={"Authorization": "Bearer s3cret"})
    assert ok.status_code == 200
    assert secured.get("/healthz").status_code == 200


def test_healthz_reports_redis(client, service_settings):
    assert client.get("/healthz").json() == {"status": "ok", "redis": "ok"}
    cut_off = TestClient(create_app(service_settings.model_copy(
        update={"redis_url": f"redis://127.0.0.1:{free_port()}/0"})))
    response = cut_off.get("/healthz")
    assert response.status_code == 503 and response.json()["status"] == "error"
    response = cut_off.get(f"/v1/jobs/{'a' * 22}")
    assert response.status_code == 503 and "job store unavailable" in response.json()["detail"]


def test_openapi_documents_the_contract(client):
    schema = client.get("/openapi.json").json()
    assert {"/v1/jobs", "/v1/jobs/{job_id}", "/v1/jobs/{job_id}/boxes",
            "/v1/jobs/{job_id}/result", "/healthz"} <= schema["paths"].keys()
    post = schema["paths"]["/v1/jobs"]["post"]
    assert "202" in post["responses"] and "422" in post["responses"]
    for path, method, codes in [("/v1/jobs", "post", {"401", "413", "422", "503"}),
                                ("/v1/jobs", "get", {"401", "422", "503"}),
                                ("/v1/jobs/{job_id}", "get", {"401", "404", "503"}),
                                ("/v1/jobs/{job_id}", "delete", {"204", "401", "404", "503"}),
                                ("/v1/jobs/{job_id}/boxes", "get", {"401", "404", "422"}),
                                ("/v1/jobs/{job_id}/result", "get", {"401", "404", "409"})]:
        assert codes <= schema["paths"][path][method]["responses"].keys(), (path, method)
    assert schema["components"]["schemas"]["JobRequest"]["examples"]


def test_job_ids_are_unguessable(client):
    ids = {submit(client, mechanism("fourbar"), sigma=0.2) for _ in range(3)}
    assert len(ids) == 3 and all(len(i) >= 20 for i in ids)


@pytest.mark.parametrize(("stored", "pending", "phases", "shown"), [
    ("queued", 4, [], "queued"),
    ("running", 4, ["solving"], "solving"),
    ("running", 2, ["classifying"], "solving"),  # a task still waits: it may pave
    ("running", 2, ["classifying", "classifying"], "classifying"),
    ("running", 1, ["solving"], "solving"),
    ("cancelled", 3, ["solving"], "cancelled"),
    ("truncated", 0, [], "truncated"),
])
def test_public_status(stored, pending, phases, shown):
    assert status_of({"status": stored, "pending": str(pending)}, phases) == shown


@pytest.mark.parametrize("size", [1, 7, 10, 1000])
def test_joined_pieces_keep_every_character(size):
    chunks = [f"box {k}," * (k % 5) for k in range(40)]
    pieces = list(joined(iter(chunks), size))
    assert "".join(pieces) == "".join(chunks)
    assert all(len(p) >= size for p in pieces[:-1])
