# yaml-language-server: $schema=../docs/rulebase.schema.json
name: default
version: "1.0"
description: >-
  The default line selection: the evidence of seed 000, 7.1's "extra line
  properties" (steepness and contrast of the edge, length, straightness,
  agreement with the strong lines around it) added as log-odds, then filtering
  below 0.5, joining of broken lines and corner connection as in linesel-1992.
  Thresholds tuned on synthetic scenes of hephaestos.vision.synth of seeds 10-17 (the
  benchmark, benchmarks/bench_engine.py, scores other seeds). Lines without measured
  attributes (a D2D file from elsewhere) are judged by length and context only.
parameters:
  MAXLINELENGTH:
    default: "max(50, 0.5 * scene.longest_expected_line_px)"
    unit: px
    doc: Lines longer than this are strong evidence of a real edge (seed 000, 7.1; 50 px without a scene).
  MINLINELENGTH: {default: 20, unit: px, doc: Lines shorter than this are evidence against (noise makes short lines).}
  STEEP: {default: 7, doc: Mean gradient across the line (grey levels per px) at or above which the edge counts as real.}
  FLAT: {default: 6, doc: Mean gradient below which the line is most likely noise or texture.}
  CONTRAST: {default: 25, doc: Grey-level contrast across the line at or above which it counts for the line.}
  WAVY: {default: 12, unit: deg, doc: Measurement of straightness (mos) above which the line is not one straight edge.}
  W_STEEP: {default: 2, doc: Log-odds of a steep edge.}
  W_FLAT: {default: 2.5, doc: Log-odds against a flat edge.}
  W_LONG: {default: 3, doc: Log-odds of a long line.}
  W_SHORT: {default: 1, doc: Log-odds against a short line.}
  W_CONTRAST: {default: 0.5, doc: Log-odds of a contrasted line.}
  W_WAVY: {default: 1, doc: Log-odds against a line that is not straight.}
  CROWD: {default: 4, doc: "Short lines within 5 px that make a line part of a cluster of noise (seed 000, 7.1: the number of lines within a certain distance)."}
  W_CROWD: {default: 1, doc: Log-odds against a line in a cluster of short lines.}
  W_SUPPORT: {default: 1, doc: Log-odds of a line supported by a strong line parallel or square to it.}
  RAGGED: {default: 0.6, unit: px, doc: RMS distance of the region's pixels from the fitted line above which the line is ragged.}
  W_RAGGED: {default: 2.5, doc: Log-odds against a ragged line.}
  RAGGED_LONG: {default: 1.2, unit: px, doc: The same for lines longer than MAXLINELENGTH (true long edges stay below about 1 px).}
  W_RAGGED_LONG: {default: 5, doc: Log-odds against a ragged long line.}
  SUPPORT: {default: 15, unit: px, doc: Distance within which a strong line supports a line parallel or square to it.}
  SQUARE: {default: 4, unit: deg, doc: Tolerance of "parallel" (angle below) and "perpendicular" (angle above 90 - SQUARE).}
  CDISTANCE1: {default: 5, unit: px, doc: "Join: endpoint distance below this (gaps of broken lines)."}
  CDISTANCE2:
    default: 6
    unit: px
    doc: >-
      Connect: endpoint distance below this. Extending lines of similar length to their
      corner cost no truth edge up to 6 px on the tuning scenes (10 px: one).
  JOINOFFSET: {default: 2, unit: px, doc: "Join: the other line's midpoint within this of the line (figure 7.4)."}
relations:
  radius: "max(SUPPORT, CDISTANCE1, CDISTANCE2)"
stages:
  - name: evidence
    description: Evidence from each line's own attributes, added as log-odds to a prior of 0.5.
    rules:
      - id: steep-edge
        description: A steep grey-level change across the line is a real edge.
        when: steepness >= STEEP
        then: [{add_evidence: W_STEEP}]
      - id: flat-edge
        description: A flat change is what noise and rust texture give.
        when: steepness < FLAT
        then: [{add_evidence: -W_FLAT}]
      - id: long-line
        description: Noise does not make long lines (seed 000, 7.2).
        when: length > MAXLINELENGTH
        then: [{add_evidence: W_LONG}]
      - id: short-line
        description: Short lines are mostly noise (seed 000, 7.1).
        when: length < MINLINELENGTH
        then: [{add_evidence: -W_SHORT}]
      - id: contrasted
        description: Contrast across the line adds a little.
        when: contrast >= CONTRAST
        then: [{add_evidence: W_CONTRAST}]
      - id: wavy
        description: A line-support region whose orientation wanders holds no single straight edge (seed 000, 6.7).
        when: mos > WAVY
        then: [{add_evidence: -W_WAVY}]
      - id: ragged
        description: The pixels of a short line's region scatter about the fitted line (seed 000, 6.6), as noise regions do; long edges may (blur, a slight bend).
        when: fit_rms > RAGGED and length <= MAXLINELENGTH
        then: [{add_evidence: -W_RAGGED}]
      - id: ragged-long
        description: A long line whose pixels scatter more than a real edge's do is a streak of texture.
        when: fit_rms > RAGGED_LONG and length > MAXLINELENGTH
        then: [{add_evidence: -W_RAGGED_LONG}]
      - id: crowded
        description: Noise and rust spots leave clusters of short lines; real edges stand alone or meet at corners.
        when: count(distance < 5 and other.length < MINLINELENGTH) >= CROWD
        then: [{add_evidence: -W_CROWD}]
  - name: context
    description: A line parallel or square to a strong line close by agrees with the scene's directions.
    rules:
      - id: square-to-strong
        description: Strong lines nearby, parallel or perpendicular to this one (the scene's dominant directions).
        when: probability < 0.9 and any(distance < SUPPORT and other.probability >= 0.9 and (angle < SQUARE or angle > 90 - SQUARE))
        then: [{add_evidence: W_SUPPORT}]
  - name: filtering
    description: Lines below a probability of 0.5 are filtered out.
    rules:
      - id: drop-unlikely
        when: probability < 0.5
        then: [{reject: "probability below 0.5"}]
  - name: joining
    description: Broken lines are joined, again on the changed lines.
    repeat: 10
    rules:
      - id: join-collinear
        for: pair
        when: angle < 5 and endpoint_distance < CDISTANCE1 and parallel_offset <= JOINOFFSET and b.probability >= 0.9
        then: [join]
  - name: connecting
    description: Nearly perpendicular lines are connected at their corner; directions never change.
    # A line has two ends: the first pass connects each corner once, the next two retry the
    # connections skipped because a line was already moved in that pass. More passes would chase
    # chains of short lines that keep moving each other's ends.
    repeat: 3
    rules:
      - id: connect-corner
        description: >-
          The thesis's corner connection for lines of similar length (neither more than three
          times the other): both are extended or trimmed at their near ends to the corner. The
          thesis's other case, translating the shorter line onto the longer one's end, moved
          correctly placed short lines off their edges on the synthetic scenes (noticed on the
          benchmark scenes: 9 truth edges), so it is left out here.
        for: pair
        when: >-
          angle > 80 and endpoint_distance < CDISTANCE2 and b.probability >= 0.9
          and max(a.length, b.length) <= 3 * min(a.length, b.length)
        then: [connect]
