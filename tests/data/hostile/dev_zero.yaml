# A device that never ends: refused before reading.
# args: check /dev/zero
# exit: 2
# expect: /dev/zero: found a character device, expected a regular YAML file
name: unused
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
