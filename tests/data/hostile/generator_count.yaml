# A generator count of 10^12 (numpy would allocate it before placing one).
# args: check {file}
# exit: 2
# expect: obstacles.generate.count: found 1000000000000, expected at most 500 (limits.obstacles
name: many-obstacles
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
obstacles: {generate: {count: 1000000000000}}
