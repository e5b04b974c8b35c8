name: m
version: "1"
stages:
  - <<: {name: s}
    rules: [{id: r, then: [reject]}]
