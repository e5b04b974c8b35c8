# yaml-language-server: $schema=../../../docs/ruletest.schema.json
# Pothole hypotheses from blobs given as data (as PotholeSurvey matches them with the pothole
# model through the camera): size_tolerance 0.3 throughout; a blob name left out is unknown.
rules: ../potholes.yaml
description: The candidate rule, the confirmation and every rejection of rules/potholes.yaml.
cases:
  - name: a blob of the model's size and shape is a pothole
    lines: []
    scene: {width: 640, height: 480}
    blobs:
      - {located: true, expected_minor_px: 12, major_ratio: 1.05, minor_ratio: 0.95, size_tolerance: 0.3, fill_ratio: 0.97, expected_aspect: 0.5,
         angle_error: 4, touches_border: false, expected_inside: true}
    expect:
      hypotheses: [{kind: pothole, blob: 0, status: confirmed, confidence: 0.9166666667, fired: [located-blob, matches-model]}]
    tolerance: 1.0e-6
  - name: a blob that matches where the model's image is a sliver too thin to verify is rejected
    lines: []
    scene: {width: 640, height: 480}
    blobs:
      - {located: true, expected_minor_px: 1.8, major_ratio: 1.0, minor_ratio: 1.0, size_tolerance: 0.3, fill_ratio: 0.95,
         expected_aspect: 0.13, angle_error: 2, touches_border: false, expected_inside: true}
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-thin-to-verify], not_fired: [matches-model]}]
  - name: a blob not on the ground in front of the camera is no candidate
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: false, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1}]
    expect:
      hypothesis_count: 0
      not_fired: [located-blob]
  - name: a white spot is too small
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 0.4, minor_ratio: 0.35, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-small], not_fired: [matches-model, too-large]}]
  - name: a lane line is too large
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 4, minor_ratio: 0.9, size_tolerance: 0.3, fill_ratio: 0.95, expected_aspect: 0.5, angle_error: 60}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-large, wrong-direction], not_fired: [too-small]}]
  - name: a ragged blob is not a filled ellipse
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 0.6, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [not-an-ellipse]}]
  - name: an elongated blob across the expected direction is rejected
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 0.5, angle_error: 45,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [wrong-direction], not_fired: [matches-model]}]
  - name: a round expected ellipse has no direction to check
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 0.9, angle_error: 45,
             touches_border: false}]
    expect:
      hypotheses: [{kind: pothole, status: confirmed, fired: [matches-model], not_fired: [wrong-direction]}]
  - name: a blob cut off by the image edge is rejected
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: true, expected_inside: false}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [cut-off], not_fired: [matches-model]}]
  - name: a blob at the edge whose whole expected ellipse is inside is not cut off
    lines: []
    scene: {width: 640, height: 480}
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: true, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: confirmed, not_fired: [cut-off]}]
  - name: a blob longer than the model's image only along its major axis is too large
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1.5, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-large], not_fired: [matches-model, too-small]}]
  - name: a blob wider than the model's image only across is too large
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1.1, minor_ratio: 1.5, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-large], not_fired: [matches-model]}]
  - name: a blob narrower than the model's image only across is too small
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 0.5, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-small], not_fired: [matches-model, too-large]}]
  - name: a blob shorter than the model's image only along is too small
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 0.5, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [too-small]}]
  - name: a blob overfilling its ellipse is not one
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1.3, expected_aspect: 1,
             touches_border: false, expected_inside: true}]
    expect:
      hypotheses: [{kind: pothole, status: rejected, fired: [not-an-ellipse], not_fired: [matches-model]}]
  - name: a blob away from the edge is not cut off even when the expected ellipse leaves the image
    lines: []
    blobs: [{located: true, expected_minor_px: 12, major_ratio: 1, minor_ratio: 1, size_tolerance: 0.3, fill_ratio: 1, expected_aspect: 1,
             touches_border: false, expected_inside: false}]
    expect:
      hypotheses: [{kind: pothole, status: confirmed, not_fired: [cut-off]}]
