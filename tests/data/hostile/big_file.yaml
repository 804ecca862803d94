# A 2 MiB file: refused by its size, before it is read.
# args: check {big}
# exit: 2
# expect: found 2097152 bytes, expected a file of at most 1048576 bytes
name: unused
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
