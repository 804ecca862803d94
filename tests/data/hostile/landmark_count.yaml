# 10^12 generated landmarks.
# args: check {file}
# exit: 2
# expect: landmarks.generate.count: found 1000000000000, expected at most 500 (limits.landmarks
name: many-landmarks
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
landmarks: {generate: {count: 1000000000000}}
