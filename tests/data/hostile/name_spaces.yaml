# A name of spaces only.
# args: check {file}
# exit: 2
# expect: name: found '   ', expected a name usable in file names
name: "   "
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
