"""3-D DXF of confirmed seams, for the robot program generator: written, audited, read back."""

import math

import ezdxf
import pytest
from click.testing import CliRunner
from ezdxf import recover

from hephaestos.app.cli import main
from hephaestos.formats.dxf import APPID, DXFError, load_seams_dxf, save_seams_dxf
from hephaestos.formats.dxf_seams import DxfSeam
from hephaestos.models import Hypothesis
from tests.paths import ROOT

SAMPLES = ROOT / "samples"


def _hypothesis(id, kind, status, segment, seam="F1", parts=("S1", "G1")):
    return Hypothesis(id=id, kind=kind, refers_to="seam", workpiece="WP-X", seam=seam, seam_type=kind,
                      parts=list(parts), confidence=0.25 * id, status=status, world_segment_mm=segment)


def test_confirmed_seams_round_trip_in_3d(tmp_path):
    hyps = [
        _hypothesis(1, "fillet", "confirmed", [0.0, 10.0, 0.0, 500.0, 10.0, 0.0]),
        _hypothesis(2, "corner", "confirmed", [5.0, 6.0, 0.0, 5.0, 6.0, 120.0], seam="C1", parts=("L1",)),
        _hypothesis(3, "butt", "rejected", [0.0, 0.0, 0.0, 1.0, 1.0, 0.0], seam="B1"),
        Hypothesis(id=4, kind="pothole", refers_to="blob", confidence=0.9, status="confirmed",
                   world_point_mm=[0.0, 2400.0, 0.0]),
    ]
    path = tmp_path / "seams.dxf"
    assert save_seams_dxf(path, hyps) == 2
    seams = load_seams_dxf(path)
    assert [(s.id, s.kind, s.seam, s.parts, s.workpiece) for s in seams] == [
        (1, "fillet", "F1", ["S1", "G1"], "WP-X"), (2, "corner", "C1", ["L1"], "WP-X")]
    assert seams[1].start == (5.0, 6.0, 0.0) and seams[1].end == (5.0, 6.0, 120.0)
    assert seams[0].confidence == pytest.approx(0.25)
    doc, auditor = recover.readfile(path)
    assert not auditor.has_errors and doc.header["$INSUNITS"] == 4
    assert {layer.dxf.name for layer in doc.layers} >= {"SEAM-FILLET", "SEAM-CORNER"}


def test_a_line_without_seam_data_is_named(tmp_path):
    doc = ezdxf.new()
    handle = doc.modelspace().add_line((0, 0, 0), (1, 1, 1)).dxf.handle
    doc.saveas(tmp_path / "foreign.dxf")
    with pytest.raises(DXFError, match=rf"foreign.dxf: LINE #{handle} .* no HEPHAESTOS data"):
        load_seams_dxf(tmp_path / "foreign.dxf")


def test_hypotheses_command_writes_the_seams_dxf(tmp_path):
    db = tmp_path / "d.sqlite"
    runner = CliRunner()
    assert runner.invoke(main, ["db", "--db", str(db), "init"]).exit_code == 0
    args = ["hypotheses", str(SAMPLES / "workpiece-stiff.png"), "--workpiece", "WP-STIFF", "--camera", "thesis-mx",
            "--pose", "top-down-1m", "--db", str(db), "--out", str(tmp_path / "h.json")]
    res = runner.invoke(main, args + ["--dxf", str(tmp_path / "seams.dxf")])
    assert res.exit_code == 0, res.output
    [seam] = load_seams_dxf(tmp_path / "seams.dxf")
    assert (seam.kind, seam.seam, seam.workpiece) == ("fillet", "F1", "WP-STIFF")
    assert seam.start[2] == seam.end[2] == 0.0  # on the groundplate
    bad = runner.invoke(main, args + ["--dxf", str(tmp_path / "seams.txt")])
    assert bad.exit_code == 2 and "name it *.dxf" in bad.output


def test_the_layout_a_cad_program_and_the_robot_program_generator_read(tmp_path):
    seam = _hypothesis(1, "fillet", "confirmed", [0.0, 295.0, 0.0, 600.0, 295.0, 0.0])
    seam.measures["sigma_mm"] = 0.7
    edge = DxfSeam(id=22, kind="", seam=None, parts=[], workpiece="WP-X", confidence=math.nan,
                   start=(50.0, 305.0, 80.0), end=(550.0, 305.0, 80.0), sigma_mm=1.5, line_class="measured")
    path = tmp_path / "seams3d.dxf"
    assert save_seams_dxf(path, [seam], [edge], not_measurable=3) == 1
    doc, auditor = recover.readfile(path)
    assert not auditor.has_errors and doc.header["$INSUNITS"] == 4 and APPID in doc.appids
    assert dict(doc.header.custom_vars) == {"HEPHAESTOS_CONTENT": "seams3d", "HEPHAESTOS_NOT_MEASURABLE": "3"}
    low, high = doc.header["$EXTMIN"], doc.header["$EXTMAX"]
    assert low[0] < 0.0 and low[1] < 295.0 and high[0] > 600.0 and high[1] > 305.0 and high[2] > 80.0
    by_layer = {e.dxf.layer: e for e in doc.modelspace().query("LINE")}
    assert by_layer.keys() == {"SEAM-FILLET", "LINES-MEASURED"}
    assert [(c, v) for c, v in by_layer["SEAM-FILLET"].get_xdata(APPID)] == [
        (1071, 1), (1040, 0.25), (1000, "class=seam"), (1000, "type=fillet"), (1000, "seam=F1"),
        (1000, "parts=S1,G1"), (1000, "workpiece=WP-X"), (1000, "sigma_mm=0.7"), (1000, "degenerate=0"),
        (1000, "depth=face")]
    assert not any(c == 1040 for c, _ in by_layer["LINES-MEASURED"].get_xdata(APPID))  # confidence not known
    [read_seam] = load_seams_dxf(path)
    assert (read_seam.sigma_mm, read_seam.degenerate, read_seam.line_class, read_seam.depth) == (
        0.7, False, "seam", "face")
    read_seam, read_edge = load_seams_dxf(path, other_lines=True)
    assert (read_edge.id, read_edge.layer, read_edge.sigma_mm, read_edge.start, read_edge.end) == (
        22, "LINES-MEASURED", 1.5, edge.start, edge.end)
    assert math.isnan(read_edge.confidence) and read_edge.kind == "" and read_edge.seam is None


def test_a_seams_dxf_of_the_first_layout_still_reads(tmp_path):
    doc = ezdxf.new()
    doc.appids.add(APPID)
    line = doc.modelspace().add_line((0, 0, 0), (10, 0, 0), dxfattribs={"layer": "SEAM-BUTT"})
    line.set_xdata(APPID, [(1071, 4), (1040, 0.5), (1000, "seam=B1"), (1000, "parts=P1,P2"), (1000, "workpiece=W")])
    doc.saveas(tmp_path / "old.dxf")
    [seam] = load_seams_dxf(tmp_path / "old.dxf")
    assert (seam.id, seam.kind, seam.seam, seam.parts, seam.confidence) == (4, "butt", "B1", ["P1", "P2"], 0.5)
    assert math.isnan(seam.sigma_mm) and not seam.degenerate and seam.depth == ""


def test_bad_lines_are_refused_and_nothing_is_written(tmp_path):
    path = tmp_path / "s.dxf"
    with pytest.raises(DXFError, match=r"s.dxf: line 1 \(seam 'F1'\) has a non-finite endpoint"):
        save_seams_dxf(path, [_hypothesis(1, "fillet", "confirmed", [0.0, 0.0, 0.0, math.nan, 1.0, 0.0])])
    odd = DxfSeam(id=2, kind="", seam=None, parts=[], workpiece=None, confidence=math.nan, start=(0.0, 0.0, 0.0),
                  end=(1.0, 0.0, 0.0), line_class="guessed")
    with pytest.raises(DXFError, match="line 2: unknown line class 'guessed'; classes: seam, measured"):
        save_seams_dxf(path, [], [odd])
    assert not path.exists()


def test_the_reconstruct_dxf_holds_the_seams_and_the_other_measured_lines(tmp_path):
    """``reconstruct --dxf`` writes through save_seams3d_dxf: the seam F1, and the stiffener's top edge."""
    from hephaestos.domain_db import DomainDB, Pose, Trajectory, bundled_fixture
    from hephaestos.simulation.sequences import render_sequence
    from hephaestos.surveys.sequence import save_seams3d_dxf, survey_sequence

    start = Pose(name="s", position=(300.0, 100.0, 1000.0), look_at=(300.0, 100.0, 0.0), up=(0.0, 1.0, 0.0))
    trajectory = Trajectory(name="across-f1", camera="thesis-mx", start=start, moves=[(0.0, 38.0, 0.0)] * 5)
    with DomainDB(tmp_path / "d.sqlite") as ddb:
        ddb.import_fixture(bundled_fixture())
        wp, cam = ddb.workpiece("WP-STIFF"), ddb.camera("thesis-mx")
    seq = render_sequence(wp, cam, trajectory, seed=5, supersample=2)
    result = survey_sequence(seq.images, cam, trajectory, workpiece=wp)
    assert save_seams3d_dxf(tmp_path / "seams3d.dxf", result, wp) == 1
    seam, *others = load_seams_dxf(tmp_path / "seams3d.dxf", other_lines=True)
    assert (seam.seam, seam.kind, seam.layer, seam.parts) == ("F1", "fillet", "SEAM-FILLET", ["S1", "G1"])
    assert 0.0 < seam.sigma_mm < 10.0 and seam.confidence > 0.0
    tracks = {m.track for m in result.seams if m.measured}
    assert len(others) == sum(ln.measurable for ln in result.lines) - 1 and others
    assert all(o.layer == "LINES-MEASURED" and o.id not in tracks and o.workpiece == "WP-STIFF" for o in others)
    assert any(abs(o.start[2] - 80.0) < 5.0 and abs(o.start[1] - 305.0) < 5.0 for o in others)  # the top edge
