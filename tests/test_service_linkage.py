"""The service takes the linkage format like the equation format."""

from __future__ import annotations

import json

from service_support import mechanism

from service.models import FIVEBAR_LINKAGE
from solver.model import load_mechanism


def test_a_linkage_job_is_accepted(client):
    response = client.post("/v1/jobs", json={"mechanism": FIVEBAR_LINKAGE,
                                             "options": {"sigma": 0.5, "max_boxes": 20}})
    assert response.status_code == 202, response.text
    assert client.get(response.headers["location"]).json()["mechanism"] == "fivebar"


def test_a_bad_linkage_is_422_naming_the_field(client):
    bad = {**FIVEBAR_LINKAGE, "joints": [*FIVEBAR_LINKAGE["joints"][:4],
                                         {**FIVEBAR_LINKAGE["joints"][4], "bodies": ["dist1",
                                                                                     "distal2"]}]}
    response = client.post("/v1/jobs", json={"mechanism": bad})
    assert response.status_code == 422
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "mechanism", "joints", 4, "bodies", 1]
    assert "unknown body 'distal2'" in error["msg"]


def test_the_openapi_example_is_the_five_bar_of_the_examples():
    example = {key: value for key, value in mechanism("linkages/fivebar").items()
               if key != "description"}
    assert example == FIVEBAR_LINKAGE
    assert load_mechanism(FIVEBAR_LINKAGE).name == "fivebar"


def test_a_nan_point_coordinate_is_422_naming_the_linkage_field(client):
    doc = mechanism("linkages/slider_crank")
    doc["bodies"][1]["points"]["B"] = ["NAN", 0]
    text = json.dumps({"mechanism": doc}).replace('"NAN"', "NaN")
    response = client.post("/v1/jobs", content=text.encode(),
                           headers={"content-type": "application/json"})
    assert response.status_code == 422, response.text
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "mechanism", "bodies", 1, "points", "B", 0]
    assert "must be finite" in error["msg"]


def test_an_actuated_yes_is_422(client):
    doc = mechanism("linkages/slider_crank")
    doc["joints"][0]["actuated"] = "yes"
    response = client.post("/v1/jobs", json={"mechanism": doc})
    assert response.status_code == 422, response.text
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "mechanism", "joints", 0, "actuated"]


def test_a_bad_output_value_is_422_at_the_linkage_field(client):
    doc = {**FIVEBAR_LINKAGE, "output": {**FIVEBAR_LINKAGE["output"], "values": {"x": 2e6}}}
    response = client.post("/v1/jobs", json={"mechanism": doc})
    assert response.status_code == 422, response.text
    [error] = response.json()["detail"]
    assert error["loc"] == ["body", "mechanism", "output", "values", "x"]
    assert "at most 1e+06" in error["msg"]
