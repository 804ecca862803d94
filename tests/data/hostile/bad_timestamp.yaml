# A YAML timestamp that is no date.
# args: check {file}
# exit: 2
# expect: YAML value error
name: 2024-13-45
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
