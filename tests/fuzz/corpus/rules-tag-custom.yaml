name: !custom t
version: "1"
stages: []
