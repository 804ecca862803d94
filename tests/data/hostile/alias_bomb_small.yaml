# An alias bomb under the value bound (9^4 strings) in the name: the error shows 40 characters.
# args: check {file}
# exit: 2
# expect: name: found [[[['xxxxxxxxxxxxxxxxxxxx', 'xxxxxxxx..., expected a non-empty string
# max-output: 600
bomb:
  a0: &a0 "xxxxxxxxxxxxxxxxxxxx"
  a1: &a1 [*a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0]
  a2: &a2 [*a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1]
  a3: &a3 [*a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2]
  a4: &a4 [*a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3]
name: *a4
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
