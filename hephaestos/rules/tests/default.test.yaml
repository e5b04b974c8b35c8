# yaml-language-server: $schema=../../../docs/ruletest.schema.json
# The default line selection (rules/default.yaml, version 2.3). Lines without measured attributes
# are judged by length (W_LENGTH 0.084 per px from LENGTH 45 px, capped at LENGTH_CAP 60 px without
# a scene) and context only; "a strong line" below carries the detector's measurements of a clear
# edge: log10_nfa -30, steepness_snr 6, 2 region pixels per px, fit_rms 0.3, mos 3,
# sigma_intercept 0.5 (evidence +3.75 besides its length).
rules: ../default.yaml
description: Evidence, context, filtering, joining and connecting of rules/default.yaml.
cases:
  - name: a long line without measurements is judged by its length alone
    note: "0.084 * (60 - 45) = 1.26 log-odds: probability 0.779."
    lines: [{at: [0, 100, 100, 100]}]
    expect:
      lines: [{id: 1, probability: 0.7790, status: kept, fired: [line-length], not_fired: [measured]}]
    tolerance: 1.0e-4
  - name: a short line without measurements is filtered
    note: "0.084 * (20 - 45) = -2.1 log-odds: probability 0.109."
    lines: [{at: [0, 100, 20, 100]}]
    expect:
      lines: [{id: 1, probability: 0.1091, status: rejected, fired: [line-length, drop-unlikely]}]
    tolerance: 1.0e-4
  - name: a clear edge is strong
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
    expect:
      lines: [{id: 1, probability: 0.99337, status: kept, fired: [measured, line-length]}]
    tolerance: 1.0e-4
  - name: a line that noise makes often is weak however long
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: 5, nfa_samples: 100, steepness_snr: 1, n_pixels: 60, fit_rms: 1.5, mos: 20, sigma_intercept: 10}
    expect:
      lines: [{id: 1, status: rejected, fired: [measured, drop-unlikely]}]
  - name: a weak line parallel to a strong one is supported
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [30, 110, 70, 110]}
    expect:
      lines: [{id: 2, status: kept, fired: [square-to-strong], not_fired: [meets-strong, continues-strong]}]
  - name: a weak line ending on a strong one square to it meets it
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [50, 102, 50, 142]}
    expect:
      lines: [{id: 2, status: kept, fired: [square-to-strong, meets-strong]}]
  - name: a weak piece past a strong line's end continues it
    note: "The gap of 8 px is above CDISTANCE1 (5): it is not joined."
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [108, 100, 148, 100]}
    expect:
      lines: [{id: 2, status: kept, fired: [continues-strong]}]
      kept: [1, 2]
  - name: two weak pieces end to end support each other
    lines: [{at: [0, 100, 40, 100]}, {at: [48, 100, 88, 100]}]
    expect:
      lines:
        - {id: 1, status: kept, fired: [collinear-pieces], not_fired: [continues-strong, square-to-strong]}
        - {id: 2, status: kept, fired: [collinear-pieces]}
  - name: two weak parallel pieces side by side are not pieces of one edge
    lines: [{at: [0, 100, 40, 100]}, {at: [0, 108, 40, 108]}]
    expect:
      lines: [{id: 1, status: rejected}, {id: 2, status: rejected}]
      not_fired: [collinear-pieces]
  - name: a cluster of short lines is crowded
    lines:
      - {at: [100, 100, 130, 100]}
      - {at: [100, 102, 110, 102]}
      - {at: [112, 103, 122, 103]}
      - {at: [120, 98, 128, 98]}
      - {at: [104, 97, 114, 97]}
    expect:
      lines: [{id: 1, fired: [crowded], status: rejected}]
  - name: a line crossed by steep lines at oblique angles lies in a texture
    note: >-
      Three steep (steepness_snr 8) lines at 45 degrees cross a 50 px line: more than one per
      TEXTURE_SPACING (25 px). 0.084 * (50 - 45) - 2 = -1.58 log-odds: probability 0.171.
    lines:
      - {at: [0, 100, 50, 100]}
      - {at: [5, 94, 17, 106], steepness_snr: 8}
      - {at: [20, 94, 32, 106], steepness_snr: 8}
      - {at: [35, 94, 47, 106], steepness_snr: 8}
    expect:
      lines: [{id: 1, probability: 0.1708, status: rejected, fired: [textured], not_fired: [crowded]}]
    tolerance: 1.0e-4
  - name: steep lines square to a line are no texture
    lines:
      - {at: [0, 100, 50, 100]}
      - {at: [11, 94, 11, 106], steepness_snr: 8}
      - {at: [26, 94, 26, 106], steepness_snr: 8}
      - {at: [41, 94, 41, 106], steepness_snr: 8}
    expect:
      lines: [{id: 1, probability: 0.6035, status: kept}]
      not_fired: [textured]
    tolerance: 1.0e-4
  - name: oblique lines no steeper than noise makes are no texture
    lines:
      - {at: [0, 100, 50, 100]}
      - {at: [5, 94, 17, 106], steepness_snr: 3}
      - {at: [20, 94, 32, 106], steepness_snr: 3}
      - {at: [35, 94, 47, 106], steepness_snr: 3}
    expect:
      lines: [{id: 1, status: kept}]
      not_fired: [textured]
  - name: steep oblique lines farther than TEXTURE_RADIUS leave a line alone
    lines:
      - {at: [0, 100, 50, 100]}
      - {at: [5, 112, 17, 124], steepness_snr: 8}
      - {at: [20, 112, 32, 124], steepness_snr: 8}
      - {at: [35, 112, 47, 124], steepness_snr: 8}
    expect:
      lines: [{id: 1, status: kept}]
      not_fired: [textured]
  - name: a piece of an edge through a texture is not judged a texture's line
    lines:
      - {at: [0, 100, 50, 100]}
      - {at: [5, 94, 17, 106], steepness_snr: 8}
      - {at: [20, 94, 32, 106], steepness_snr: 8}
      - {at: [35, 94, 47, 106], steepness_snr: 8}
      - {at: [58, 100, 108, 100]}
    expect:
      lines: [{id: 1, status: kept, fired: [collinear-pieces], not_fired: [textured]}]
  - name: two strong pieces of a broken edge are joined
    lines:
      - {at: [0, 100, 100, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [103, 100, 203, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
    expect:
      joins: [[1, 2]]
      lines: [{id: 1, status: merged, merged_into: 3, fired: [join-collinear]}]
      kept: [3]
  - name: strong lines of similar length are connected at their corner
    lines:
      - {at: [0, 100, 97, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [100, 103, 100, 183], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
    expect:
      connections: [[1, 2]]
      lines: [{id: 1, at: [0, 100, 100, 100]}, {id: 2, at: [100, 100, 100, 183]}]
    at_tolerance: 1.0e-6
  - name: a strong line less than a third of the other's length is not connected
    lines:
      - {at: [0, 100, 97, 100], log10_nfa: -30, nfa_samples: 100, steepness_snr: 6, n_pixels: 200, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
      - {at: [100, 103, 100, 133], log10_nfa: -30, nfa_samples: 60, steepness_snr: 6, n_pixels: 60, fit_rms: 0.3, mos: 3, sigma_intercept: 0.5}
    expect:
      lines: [{id: 2, status: kept, probability: 0.9234, not_fired: [connect-corner]}]
    tolerance: 1.0e-3
  - name: with a scene, long is relative to its longest expected edge
    note: "LENGTH_CAP = 0.5 * 60 = 30 px, LENGTH = 22.5 px: a 40 px line gets 0.084 * 7.5 = 0.63 log-odds."
    scene: {width: 200, height: 200, longest_expected_line_px: 60}
    lines: [{at: [0, 100, 40, 100]}]
    expect:
      lines: [{id: 1, probability: 0.6525, status: kept}]
    tolerance: 1.0e-4
  - name: an override of W_LENGTH changes the evidence
    parameters: {W_LENGTH: 0}
    lines: [{at: [0, 100, 20, 100]}]
    expect:
      lines: [{id: 1, probability: 0.5, status: kept}]
