from schemas.robots import RobotInfo, RobotList
from tests.conftest import PAPER_Q0


def test_list_has_the_paper_arm_as_default(client):
    response = client.get("/v1/robots")
    assert response.status_code == 200
    listing = RobotList.model_validate(response.json())
    assert listing.default == "paper_arm"
    paper = next(r for r in listing.robots if r.name == "paper_arm")
    assert paper.dof == 7 and paper.source == "dh" and len(paper.dh) == 7
    assert paper.stribeck_velocity == 0.2 * 3.141592653589793 / 180
    # Paper Table 1: a3 = a4 = 5.8 m (rows 4 and 5 of the modified DH table).
    assert [row.a for row in paper.dh][3:5] == [5.8, 5.8]


def test_one_robot_and_unknown_robot(client):
    response = client.get("/v1/robots/paper_arm")
    assert response.status_code == 200
    assert RobotInfo.model_validate(response.json()).joint_names[0] == "joint1"
    missing = client.get("/v1/robots/hal9000")
    assert missing.status_code == 404
    assert missing.json()["errors"][0]["field"] == "robot"


def test_urdf_paths_stay_private(client):
    for robot in client.get("/v1/robots").json()["robots"]:
        if robot["urdf"] is not None:
            assert "/" not in robot["urdf"]


def test_every_listed_robot_resolves(client):
    for robot in client.get("/v1/robots").json()["robots"]:
        n = robot["dof"]
        q = PAPER_Q0.tolist() if n == 7 else [0.3] * n
        body = {"resolver": "gpm", "robot": robot["name"], "q": q, "dq": [0.01] * n, "twist": [0.01, 0, 0, 0, 0, 0]}
        response = client.post("/v1/resolve", json=body)
        assert response.status_code == 200, (robot["name"], response.text)
        assert len(response.json()["dq"]) == n
