# A key given twice (the last one won).
# args: check {file}
# exit: 2
# expect: line 11: found the key 'duration' twice, at lines 10 and 11
name: dup
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation:
  duration: 4
  duration: 400
