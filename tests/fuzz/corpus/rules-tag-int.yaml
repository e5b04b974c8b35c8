name: !!int x
version: "1"
stages: []
