# A list that contains itself.
# args: check {file}
# exit: 2
# expect: found more than 100000 values
name: &n [*n]
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
