# A name over two lines.
# args: check {file}
# exit: 2
# expect: name: found 'two\nlines', expected a name usable in file names
name: "two\nlines"
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
