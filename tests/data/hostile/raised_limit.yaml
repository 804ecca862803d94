# A count over a default bound is accepted when the scenario raises the bound.
# args: check {file}
# exit: 0
# expect: landmarks: 600
name: raised
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
landmarks: {generate: {count: 600}}
limits: {landmarks: 600}
