# --timeout -5.
# args: run {file} --timeout -5
# exit: 2
# expect: argument --timeout: found '-5', expected a number of seconds > 0
name: t
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
