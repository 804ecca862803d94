# A named pipe (reading would wait for a writer forever).
# args: check {fifo}
# exit: 2
# expect: found a pipe, expected a regular YAML file
name: unused
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
