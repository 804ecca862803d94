# A folder given as the scenario.
# args: check {dir}
# exit: 2
# expect: found a directory, expected a regular YAML file
name: unused
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
