# An unknown key with a bell and a line break (it reached stderr and JUnit raw).
# args: check {file}
# exit: 2
# expect: 'bad\x07\nkey': found an unknown key
name: key
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
"bad\x07\nkey": 1
