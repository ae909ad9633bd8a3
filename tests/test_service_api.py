"""The HTTP contract without workers: validation, errors, auth, limits, OpenAPI."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from service_support import free_port, mechanism, submit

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


@pytest.mark.parametrize("sigma", [0, -0.1])
def test_sigma_must_be_positive(client, sigma):
    [error] = detail(client.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                                   "options": {"sigma": sigma}}))
    assert error["loc"] == ["body", "options", "sigma"] and "greater than 0" in error["msg"]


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
    response = cut_off.get("/v1/jobs/some-id")
    assert response.status_code == 503 and "job store unavailable" in response.json()["detail"]


def test_openapi_documents_the_contract(client):
    schema = client.get("/openapi.json").json()
    assert {"/v1/jobs", "/v1/jobs/{job_id}", "/v1/jobs/{job_id}/boxes",
            "/v1/jobs/{job_id}/result", "/healthz"} <= schema["paths"].keys()
    post = schema["paths"]["/v1/jobs"]["post"]
    assert "202" in post["responses"] and "422" in post["responses"]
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
