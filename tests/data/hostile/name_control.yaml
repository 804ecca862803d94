# Control characters in the name (JUnit and MJCF could not be parsed).
# args: check {file}
# exit: 2
# expect: name: found 'bell\x07', expected a name usable in file names
name: "bell\a"
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
