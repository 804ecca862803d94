# A 10 ns control period and a 3.9 s actuation delay: the delay was counted in nominal
# periods, a queue of 3.9e8 commands (4.3 GB, then a traceback). The engines run whole
# physics steps (here 5 ms periods), so the delay is 780 of them: the run is small.
# args: run {file} --engine mujoco --no-record --quiet --out {out}
# exit: 0
# expect: mujoco: ran to its end (duration) (4.00 s simulated
name: delay-tiny-period
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4}
physics: {control_period: 1.0e-8, actuation_delay: 3.9}
