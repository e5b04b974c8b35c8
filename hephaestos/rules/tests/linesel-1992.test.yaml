# yaml-language-server: $schema=../../../docs/ruletest.schema.json
# The line selection program of seed 000, section 7.2, at the boundaries of its table:
# PI = 1.0 above MAXLINELENGTH (50); 0.75 / 0.50 for 20..50 px by the distance DISTANCE1 (15)
# to a line of PI 1.0; 0.25 / 0.00 below 20 px by DISTANCE2 (5); filtering below 0.5;
# joining and connecting with a certain partner.
rules: ../linesel-1992.yaml
description: The thesis's table (seed 000, 7.2) and the joins and connections of its program.
cases:
  - name: a line longer than MAXLINELENGTH is certain
    lines: [{at: [100, 300, 151, 300]}]
    expect:
      lines: [{id: 1, probability: 1.0, status: kept, fired: [long-line]}]
  - name: exactly MAXLINELENGTH is not longer than it
    note: "linelength > MAXLINELENGTH: 50 px is a medium line, 0.5 with no certain line near."
    lines: [{at: [100, 300, 150, 300]}]
    expect:
      lines: [{id: 1, probability: 0.5, status: kept, fired: [medium-far], not_fired: [long-line]}]
  - name: a medium line just inside DISTANCE1 of a certain line gets 0.75
    lines: [{at: [0, 0, 100, 0]}, {at: [10, 14.999, 45, 14.999]}]
    expect:
      lines:
        - {id: 1, probability: 1.0}
        - {id: 2, probability: 0.75, status: kept, fired: [medium-near-certain]}
  - name: a medium line at DISTANCE1 gets 0.5
    lines: [{at: [0, 0, 100, 0]}, {at: [10, 15, 45, 15]}]
    expect:
      lines: [{id: 2, probability: 0.5, status: kept, fired: [medium-far], not_fired: [medium-near-certain]}]
  - name: a short line just inside DISTANCE2 gets 0.25 and is filtered
    lines: [{at: [0, 0, 100, 0]}, {at: [30, 4.999, 40, 4.999]}]
    expect:
      lines: [{id: 2, probability: 0.25, status: rejected, fired: [short-near-certain, drop-unlikely]}]
  - name: a short line at DISTANCE2 gets 0.0 and is filtered
    lines: [{at: [0, 0, 100, 0]}, {at: [30, 5, 40, 5]}]
    expect:
      lines: [{id: 2, probability: 0.0, status: rejected, fired: [short-far, drop-unlikely]}]
      kept: [1]
  - name: a short line alone gets 0.0
    lines: [{at: [100, 300, 119.999, 300]}]
    expect:
      lines: [{id: 1, probability: 0.0, status: rejected, fired: [short-far]}]
      kept: []
  - name: probability 1.0 comes from the first stage only
    note: A medium line near a medium line is not near a certain one.
    lines: [{at: [0, 0, 40, 0]}, {at: [0, 5, 40, 5]}]
    expect:
      lines: [{id: 1, probability: 0.5}, {id: 2, probability: 0.5}]
      not_fired: [medium-near-certain]
  - name: a broken line is joined
    lines: [{at: [0, 0, 60, 0]}, {at: [66, 0.5, 126, 0.5]}]
    expect:
      lines:
        - {id: 1, status: merged, merged_into: 3, fired: [join-collinear]}
        - {id: 3, probability: 1.0, status: kept}
      joins: [[1, 2]]
      kept: [3]
  - name: an endpoint gap of CDISTANCE1 is not joined
    lines: [{at: [0, 0, 60, 0]}, {at: [70, 0, 130, 0]}]
    expect:
      kept: [1, 2]
      not_fired: [join-collinear]
  - name: close parallel lines are never merged (figure 7.4)
    lines: [{at: [0, 0, 100, 0]}, {at: [3, 4, 103, 4]}]
    expect:
      kept: [1, 2]
      not_fired: [join-collinear, connect-corner]
  - name: opening JOINOFFSET merges them
    parameters: {JOINOFFSET: 10}
    lines: [{at: [0, 0, 100, 0]}, {at: [3, 4, 103, 4]}]
    expect:
      joins: [[1, 2]]
  - name: a short perpendicular line is moved to the certain line's end
    lines: [{at: [0, 0, 100, 0]}, {at: [104, 3, 104, 28]}]
    at_tolerance: 1.0e-6
    expect:
      lines:
        - {id: 1, at: [0, 0, 100, 0]}
        - {id: 2, probability: 0.75, at: [100, 0, 100, 25], fired: [medium-near-certain, connect-corner]}
      connections: [[2, 1]]
  - name: lines 75 degrees apart are not connected
    lines: [{at: [30, 0, 97, 0]}, {at: [103, 4, 118.529, 61.956]}]
    expect:
      kept: [1, 2]
      not_fired: [connect-corner]
  - name: an override of MAXLINELENGTH makes a 45 px line certain
    parameters: {MAXLINELENGTH: 40}
    lines: [{at: [100, 300, 145, 300]}]
    expect:
      lines: [{id: 1, probability: 1.0, fired: [long-line]}]
  - name: a short line near a medium line is not near a certain one
    note: "distance < DISTANCE2 counts only to a line of PI 1.0."
    lines: [{at: [0, 0, 40, 0]}, {at: [10, 3, 20, 3]}]
    expect:
      lines: [{id: 2, probability: 0.0, fired: [short-far], not_fired: [short-near-certain]}]
  - name: two medium pieces of a line are not joined
    note: "The join needs a partner of PI 1.0."
    lines: [{at: [0, 0, 40, 0]}, {at: [45, 0, 85, 0]}]
    expect:
      kept: [1, 2]
      not_fired: [join-collinear]
  - name: a piece 6 degrees off the certain line's direction is not joined
    note: "Its infinite line passes through the certain line's midpoint and its end is 5.8 px from the certain line's end: only the angle keeps them apart."
    lines: [{at: [0, 0, 100, 0]}, {at: [102, 5.4654, 131.836, 8.6013]}]
    expect:
      lines: [{id: 2, probability: 0.75, status: kept}]
      not_fired: [join-collinear]
  - name: two medium lines at a corner are not connected
    lines: [{at: [0, 0, 40, 0]}, {at: [43, 3, 43, 43]}]
    expect:
      kept: [1, 2]
      not_fired: [connect-corner]
  - name: certain lines 12 px from a corner are not connected
    note: "CDISTANCE2 is 10 px."
    lines: [{at: [0, 0, 100, 0]}, {at: [112, 0, 112, 100]}]
    expect:
      lines: [{id: 1, at: [0, 0, 100, 0]}, {id: 2, at: [112, 0, 112, 100]}]
      not_fired: [connect-corner]
