# yaml-language-server: $schema=../docs/rulebase.schema.json
name: potholes
version: "1.0"
description: >-
  Pothole hypotheses (issue 4, item 5; seed 001, 3.4.3): a bright blob is a pothole when its ellipse
  matches the exact image of the pothole model (a 2 ft white circle on the ground) through the tilted
  camera where the blob lies: both semi-axes within the model's size tolerance, a filled ellipse, the
  expected direction of the major axis where the expected ellipse is elongated, and not cut off by the
  image edge. Lane lines (long and thin) and small white spots fail the size check.
parameters:
  MIN_FILL: {default: 0.85, doc: Smallest fill ratio (a filled ellipse has 1).}
  MAX_FILL: {default: 1.10, doc: Largest fill ratio.}
  MAX_ANGLE_ERROR: {default: 20, unit: deg, doc: Largest angle between the blob's and the expected major axis.}
  ROUND_ASPECT: {default: 0.8, doc: Expected ellipses rounder than this (minor / major) have no direction to check.}
  MIN_MINOR_PX: {default: 3.0, unit: px, doc: "Smallest semi-minor axis of the model's ellipse at which a blob
      is checked: a thinner one's width is the blur's and the pixel grid's (far off, where a scrap of lane line
      matches as well)."}
stages:
  - name: candidates
    description: Every blob whose centre lies on the ground in front of the camera is a candidate pothole.
    rules:
      - id: located-blob
        for: blob
        when: located
        then:
          - assert_hypothesis:
              kind: pothole
              confidence: "max(0, 1 - (abs(major_ratio - 1) + abs(minor_ratio - 1)) / (4 * size_tolerance))"
  - name: check
    description: Each candidate against the model's exact image; confirmed when every check passes.
    rules:
      - id: matches-model
        for: hypothesis
        when: >-
          kind == "pothole" and blob.expected_minor_px >= MIN_MINOR_PX
          and abs(blob.major_ratio - 1) <= blob.size_tolerance
          and abs(blob.minor_ratio - 1) <= blob.size_tolerance
          and MIN_FILL <= blob.fill_ratio <= MAX_FILL
          and (blob.expected_aspect >= ROUND_ASPECT or blob.angle_error <= MAX_ANGLE_ERROR)
          and (not blob.touches_border or blob.expected_inside)
        then: [confirm]
      - id: too-small
        description: Smaller than a 2 ft circle there (a white spot, a scrap of paper).
        for: hypothesis
        when: kind == "pothole" and (blob.major_ratio < 1 - blob.size_tolerance or blob.minor_ratio < 1 - blob.size_tolerance)
        then:
          - reject: smaller than the model's image at that place (a white spot)
      - id: too-large
        for: hypothesis
        when: kind == "pothole" and (blob.major_ratio > 1 + blob.size_tolerance or blob.minor_ratio > 1 + blob.size_tolerance)
        then:
          - reject: larger than the model's image at that place
      - id: not-an-ellipse
        for: hypothesis
        when: kind == "pothole" and (blob.fill_ratio < MIN_FILL or blob.fill_ratio > MAX_FILL)
        then:
          - reject: not a filled ellipse
      - id: wrong-direction
        for: hypothesis
        when: kind == "pothole" and blob.expected_aspect < ROUND_ASPECT and blob.angle_error > MAX_ANGLE_ERROR
        then:
          - reject: its major axis is not where the tilted camera puts the model's
      - id: too-thin-to-verify
        description: So far off that the model's image is a sliver a few px across.
        for: hypothesis
        when: kind == "pothole" and blob.expected_minor_px < MIN_MINOR_PX
        then:
          - reject: the model's image there is too thin to verify
      - id: cut-off
        for: hypothesis
        when: kind == "pothole" and blob.touches_border and not blob.expected_inside
        then:
          - reject: cut off by the image edge
