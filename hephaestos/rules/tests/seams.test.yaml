# yaml-language-server: $schema=../../../docs/ruletest.schema.json
# Seam hypotheses against expected seam lines given as data (as SeamSurvey builds them from the
# workpiece model, camera and pose). At scene.px_per_mm 1: POSITION_TOL 2 px, SEARCH 8 px,
# WIDTH_TOL 2 px, RESOLVED_WIDTH 4 px, ANGLE_TOL 5 degrees, MIN_COVERAGE 0.4.
rules: ../seams.yaml
description: Support, confirmation and every rejection of rules/seams.yaml.
cases:
  - name: both edges of a butt seam confirm it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 98, 190, 98]}, {at: [10, 102, 190, 102]}]
    expect:
      hypotheses: [{kind: butt, seam: B1, status: confirmed, confidence: 0.9, fired: [butt-edge, butt-fits]}]
      hypothesis_count: 1
  - name: one edge along a butt seam is a plate edge
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 101, 190, 101]}]
    expect:
      hypotheses: [{kind: butt, status: rejected, fired: [butt-one-edge], not_fired: [butt-fits]}]
  - name: butt edges 10 px apart are not the bead's width apart
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 95, 190, 95]}, {at: [10, 105, 190, 105]}]
    expect:
      hypotheses: [{kind: butt, status: rejected, fired: [butt-width], not_fired: [butt-fits]}]
  - name: a plate edge 10 px out is not an edge of the butt seam
    note: "max_offset 10 > 0.5 * 4 + 3 * POSITION_TOL = 8."
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 98, 190, 98]}, {at: [10, 110, 190, 110]}]
    expect:
      hypotheses: [{kind: butt, status: rejected, fired: [butt-one-edge]}]
  - name: a line on a fillet seam confirms it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}]
    lines: [{at: [10, 100.5, 190, 100.5]}]
    expect:
      hypotheses: [{kind: fillet, seam: F1, status: confirmed, fired: [fillet-foot, seam-line-fits]}]
  - name: a line on a corner seam confirms it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: C1, seam_type: corner, parts: [P1, L1], part_kind: l_strut}]
    lines: [{at: [10, 100, 190, 100]}]
    expect:
      hypotheses: [{kind: corner, seam: C1, status: confirmed, fired: [corner-edge, seam-line-fits]}]
  - name: a fillet seam 5 px off the model's is off position
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}]
    lines: [{at: [10, 105, 190, 105]}]
    expect:
      hypotheses: [{kind: fillet, status: rejected, fired: [off-position], not_fired: [seam-line-fits]}]
  - name: a part whose other edges lie 5 px out is off the model
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines:
      - {at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener, part_offset_px: 5, part_found: 1}
    lines: [{at: [10, 100, 190, 100]}]
    expect:
      hypotheses: [{kind: fillet, status: rejected, fired: [part-off-model], not_fired: [part-not-found]}]
  - name: a part with few of its edges in view is not there
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines:
      - {at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener, part_offset_px: 0, part_found: 0.1}
    lines: [{at: [10, 100, 190, 100]}]
    expect:
      hypotheses: [{kind: fillet, status: rejected, fired: [part-not-found], not_fired: [part-off-model]}]
  - name: lines covering a quarter of a seam are too short
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}]
    lines: [{at: [10, 100, 60, 100]}]
    expect:
      hypotheses: [{kind: fillet, status: rejected, fired: [too-short]}]
  - name: a line along a bent seam's short piece is not parallel to the seam
    note: "The hypothesis is measured against the seam's longest piece; the line is 10 degrees off it."
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines:
      - {at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}
      - {at: [200, 100, 259.09, 110.42], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}
    lines: [{at: [205, 100.88, 255, 109.70]}]
    expect:
      hypotheses: [{kind: fillet, status: rejected, fired: [fillet-foot, wrong-direction]}]
  - name: a line far from every expected line supports nothing
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}]
    lines: [{at: [10, 150, 190, 150]}]
    expect:
      hypothesis_count: 0
  - name: a line nearer to a part's top edge than to the fillet seam does not support it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines:
      - {at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}
      - {at: [0, 104, 200, 104], parts: [S1], part_kind: stiffener}
    lines: [{at: [10, 103.5, 190, 103.5]}]
    expect:
      hypothesis_count: 0
  - name: a line crossing the fillet seam at 6 degrees does not support it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: F1, seam_type: fillet, parts: [P1, S1], part_kind: stiffener}]
    lines: [{at: [60, 97.9, 100, 102.1]}]
    expect:
      hypothesis_count: 0
  - name: a line crossing the corner seam at 6 degrees does not support it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: C1, seam_type: corner, parts: [P1, L1], part_kind: l_strut}]
    lines: [{at: [60, 97.9, 100, 102.1]}]
    expect:
      hypothesis_count: 0
  - name: a line nearer to another edge than to the corner seam does not support it
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines:
      - {at: [0, 100, 200, 100], seam: C1, seam_type: corner, parts: [P1, L1], part_kind: l_strut}
      - {at: [0, 104, 200, 104], parts: [L1], part_kind: l_strut}
    lines: [{at: [10, 103.5, 190, 103.5]}]
    expect:
      hypothesis_count: 0
  - name: both edges of a butt seam along a third of it are too short
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 98, 70, 98]}, {at: [10, 102, 70, 102]}]
    expect:
      hypotheses: [{kind: butt, status: rejected, fired: [too-short], not_fired: [butt-fits]}]
  - name: a butt seam whose middle is 2.1 px off the model's is off position
    note: "Edges 0.7 px above and 4.9 px below the model's line: width 5.6 (within WIDTH_TOL of 4), offset 2.1 > POSITION_TOL."
    scene: {width: 300, height: 200, px_per_mm: 1.0}
    expected_lines: [{at: [0, 100, 200, 100], seam: B1, seam_type: butt, parts: [P1, P2], width_px: 4}]
    lines: [{at: [10, 99.3, 190, 99.3]}, {at: [10, 104.9, 190, 104.9]}]
    expect:
      hypotheses: [{kind: butt, status: rejected, fired: [off-position], not_fired: [butt-fits]}]
