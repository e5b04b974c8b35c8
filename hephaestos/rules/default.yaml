# yaml-language-server: $schema=../docs/rulebase.schema.json
name: default
version: "2.3"
description: >-
  The default line selection: how unlikely each line is to be noise (its a-contrario significance),
  its gradient relative to the image's measured noise, and the shape of its line-support region
  (fill, fit scatter, straightness, the uncertainty of the fitted position), with its length
  relative to the scene, and the steep lines at oblique angles around it (a texture), added as
  graded log-odds; then agreement with the strong lines around a
  line (parallel or square to one, ending on one, continuing one or a chain of pieces), then
  filtering below 0.5, joining of broken lines and corner connection as in linesel-1992. No
  threshold is in grey levels: contrast and steepness count in units of the image's own noise.
  Weights tuned on the tuning seeds and textures of hephaestos.simulation.families (every
  family); benchmarks/bench_families.py reports the held-out ones. Lines without measured
  attributes (a D2D file from elsewhere) are judged by length and context only.
parameters:
  MINLINELENGTH: {default: 20, unit: px, doc: "Lines shorter than this are short (the crowd of noise, seed 000, 7.1)."}
  NFA: {default: 7, doc: "Significance (-log10 of the line's number of false alarms) at which it is neutral evidence: NFA = 1e-7."}
  NFA_FLOOR: {default: -10, doc: Significance below this subtracts no more (a line that noise makes 1e10 times per image).}
  NFA_CAP: {default: 30, doc: Significance above this adds no more.}
  W_NFA: {default: 0.07, doc: Log-odds per unit of significance (per factor 10 of the number of false alarms).}
  SNR: {default: 3.5, doc: "Steepness in units of the gradient's noise (steepness_snr) at which it is neutral evidence."}
  SNR_CAP: {default: 4, doc: "steepness_snr above this adds no more: a real texture's edges are as steep as a part's, so steepness only speaks against a line."}
  W_SNR: {default: 0.6, doc: Log-odds per unit of steepness_snr.}
  FILL: {default: 0.7, doc: "Region pixels per px of line length at which the fill is neutral evidence."}
  FILL_CAP: {default: 1.2, doc: Fill above this adds no more.}
  W_FILL: {default: 0.9, doc: Log-odds per unit of fill.}
  RMS: {default: 0.6, unit: px, doc: RMS distance of the region's pixels from the fitted line at which the fit is neutral evidence.}
  RMS_CAP: {default: 4, unit: px, doc: "Scatter above this subtracts no more: a texture's blob or crater rim scatters 2-5 px, a part's edge under 1.6."}
  W_RMS: {default: 2.8, doc: Log-odds against per px of scatter.}
  MOS: {default: 10, unit: deg, doc: Measurement of straightness at which it is neutral evidence.}
  MOS_CAP: {default: 25, unit: deg, doc: Wandering above this subtracts no more.}
  W_MOS: {default: 0.04, doc: Log-odds against per degree of mos.}
  SIGB: {default: 5, unit: px, doc: Uncertainty of the fitted intercept at which it is neutral evidence.}
  SIGB_CAP: {default: 30, unit: px, doc: Uncertainty above this subtracts no more.}
  W_SIGB: {default: 0.06, doc: Log-odds against per px of intercept uncertainty.}
  LENGTH_CAP:
    default: "min(60, 0.5 * scene.longest_expected_line_px)"
    unit: px
    doc: >-
      Length above which length adds no more: 60 px, or half the scene's longest expected edge
      where that is shorter (a distant view, whose edges are all short).
  LENGTH: {default: "0.75 * LENGTH_CAP", unit: px, doc: "Length at which length is neutral evidence (45 px without a scene)."}
  W_LENGTH: {default: 0.084, doc: Log-odds per px of length.}
  CROWD: {default: 4, doc: "Short lines within 5 px that make a line part of a cluster of noise (seed 000, 7.1: the number of lines within a certain distance)."}
  TEXTURE_RADIUS: {default: 10, unit: px, doc: "Distance within which steep lines at oblique angles make a line's neighbourhood a texture."}
  OBLIQUE: {default: 15, unit: deg, doc: "A neighbour is oblique when its angle lies between this and 90 - OBLIQUE: neither parallel nor square."}
  TEXTURE_SPACING:
    default: 25
    unit: px
    doc: >-
      A line with more than one steep oblique neighbour per this much of its length lies in a
      texture (two per 50 px).
  W_TEXTURE: {default: 2, doc: Log-odds against a line in a texture.}
  W_CROWD: {default: 1, doc: Log-odds against a line in a cluster of short lines.}
  W_SUPPORT: {default: 3, doc: Log-odds of a line supported by a strong line parallel or square to it.}
  STRONG: {default: 0.9, doc: "Probability after the evidence stage from which a line is strong: it supports the lines around it."}
  MEET: {default: 3, unit: px, doc: "Distance within which a line ends on a strong line square to it."}
  W_MEET: {default: 3, doc: Log-odds of a line that ends on a strong line square to it.}
  COLLINEAR: {default: 3, unit: deg, doc: Angle below which a line continues another.}
  COLLINEAR_OFFSET: {default: 3, unit: px, doc: "Continuation: the other line's midpoint this close to the line's infinite line, and at most this much of it alongside the line."}
  CONTINUE: {default: 15, unit: px, doc: "Continuation: endpoint distance below this."}
  W_CONTINUE: {default: 3, doc: Log-odds of a line that continues a strong line.}
  PIECE: {default: 0.2, doc: "Probability after the evidence stage from which a collinear neighbour counts as another piece of the same edge."}
  W_PIECES: {default: 3, doc: Log-odds of a line continued by another piece of an edge.}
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
conditions:
  collinear_piece:
    when: >-
      angle < COLLINEAR and parallel_offset < COLLINEAR_OFFSET and endpoint_distance < CONTINUE
      and overlap < COLLINEAR_OFFSET
    doc: The other line is another piece of this line's edge, in line with it and end to end.
relations:
  radius: "max(SUPPORT, CDISTANCE1, CDISTANCE2, CONTINUE, TEXTURE_RADIUS)"
stages:
  - name: evidence
    description: >-
      Evidence from each line's own attributes, added as log-odds to a prior of 0.5. Each term adds
      a weight times how far its attribute lies from a neutral value (capped), so that a line is
      judged by all its measurements together: an insignificant but long, well-filled line can stay,
      a significant but sparse, scattered one can go. Weights and neutral values from a
      length-weighted logistic fit on the tuning scenes of every family (each family weighing the
      same), rounded; the intercept is in the neutral significance NFA.
    rules:
      - id: measured
        description: >-
          The detector's measurements of the line, one add_evidence each, in this order:
          significance (seed 000, 7.1's question "is this line noise?" asked a contrario: a line
          whose gradient directions agree as often as noise makes them agree is noise);
          steepness relative to the image's noise (an edge barely steeper than the noise is weak);
          the fill of the line-support region (a real edge fills it along its whole length,
          seed 000, 6.5); the scatter of the region's pixels about the fitted line (seed 000, 6.6);
          the wandering of the gradient orientation along the line (seed 000, 6.7); the
          uncertainty of the fitted position (seed 000, eq. 6.12). One rule, so that the engine
          matches each line once.
        when: >-
          nfa_samples >= 0 and steepness_snr >= 0 and n_pixels >= 0 and length > 0 and fit_rms >= 0
          and mos >= 0 and sigma_intercept >= 0
        then:
          - add_evidence: "W_NFA * (min(max(-log10_nfa, NFA_FLOOR), NFA_CAP) - NFA)"
          - add_evidence: "W_SNR * (min(steepness_snr, SNR_CAP) - SNR)"
          - add_evidence: "W_FILL * (min(n_pixels / (length / 1 px), FILL_CAP) - FILL)"
          - add_evidence: "-W_RMS * (min(fit_rms, RMS_CAP) - RMS) / 1 px"
          - add_evidence: "-W_MOS * (min(mos, MOS_CAP) - MOS) / 1 deg"
          - add_evidence: "-W_SIGB * (min(sigma_intercept, SIGB_CAP) - SIGB) / 1 px"
      - id: line-length
        description: >-
          Noise does not make long lines, and short lines are mostly noise (seed 000, 7.1 and 7.2);
          with a scene, "long" is relative to its longest expected edge.
        when: length >= 0
        then: [{add_evidence: "W_LENGTH * (min(length, LENGTH_CAP) - LENGTH) / 1 px"}]
      - id: textured
        description: >-
          A real texture (grass, stones, craters, the grain of a surface) is a field of edges as
          steep as a part's (steepness_snr above SNR_CAP, where steepness stops counting) turned
          every way, and a crowd of spots' edges is one too; a part's edge stands alone, meets other
          edges square or runs beside parallel ones. A line with more than one such steep
          neighbour at an oblique angle per TEXTURE_SPACING of its length lies in the field, however
          significant it is on its own: a texture's own straight stretches are as significant as a
          part's edges. Not a line continued by a collinear piece: a part's edge through a texture
          is found as pieces, and noise lines are seldom collinear with their neighbours.
        when: >-
          count(distance < TEXTURE_RADIUS and OBLIQUE < angle < 90 - OBLIQUE and other.steepness_snr > SNR_CAP)
          * TEXTURE_SPACING > length
          and none(collinear_piece)
        then: [{add_evidence: -W_TEXTURE}]
      - id: crowded
        description: Noise and rust spots leave clusters of short lines; real edges stand alone or meet at corners.
        when: count(distance < 5 and other.length < MINLINELENGTH) >= CROWD
        then: [{add_evidence: -W_CROWD}]
  - name: context
    description: >-
      Evidence from the lines around a line, as the evidence stage left them: seed 000, 7.1's
      "agreement with the strong lines around it" (probability STRONG or more), and the other
      pieces of a broken edge.
    rules:
      - id: square-to-strong
        description: Strong lines nearby, parallel or perpendicular to this one (the scene's dominant directions).
        when: probability < STRONG and any(distance < SUPPORT and other.probability >= STRONG and (angle < SQUARE or angle > 90 - SQUARE))
        then: [{add_evidence: W_SUPPORT}]
      - id: meets-strong
        description: >-
          A line that ends on a strong line square to it is an edge meeting that edge at a corner
          or a T (a stiffener on a plate): noise lines rarely both end on an edge and stand square to it.
        when: probability < STRONG and any(distance < MEET and other.probability >= STRONG and angle > 90 - SQUARE)
        then: [{add_evidence: W_MEET}]
      - id: continues-strong
        description: >-
          A short piece collinear with a strong line and just past its end is the rest of that
          edge, broken where its contrast fell (seed 000, 7.2's joining presumes such pieces).
        when: >-
          probability < STRONG and any(collinear_piece and other.probability >= STRONG)
        then: [{add_evidence: W_CONTINUE}]
      - id: collinear-pieces
        description: >-
          Two weak pieces in line, end to end, are more likely one faint edge broken by noise than
          two noise lines: noise lines are seldom collinear with their neighbours.
        when: >-
          probability < STRONG and any(collinear_piece and other.probability >= PIECE)
        then: [{add_evidence: W_PIECES}]
  - name: filtering
    description: Lines below a probability of 0.5 are filtered out.
    rules:
      - id: drop-unlikely
        description: A line more likely noise than edge is not passed on (seed 000, 7.2's filtering).
        when: probability < 0.5
        then: [{reject: "probability below 0.5"}]
  - name: joining
    description: Broken lines are joined, again on the changed lines.
    repeat: 10
    rules:
      - id: join-collinear
        description: >-
          Two pieces of one edge broken by a gap (seed 000, 7.2): nearly collinear, ends close, and
          the other line's midpoint on this line, so close parallel edges never merge (figure 7.4).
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
