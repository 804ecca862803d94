# Two robots whose targets are closer than their protective discs: neither can rest.
# args: check {file}
# exit: 2
# expect: robots[1].target: found [20.5, 12.0]
# expect: the two protective discs would overlap at the targets
name: targets
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12]}
  - {start: [5, 20], target: [20.5, 12]}
