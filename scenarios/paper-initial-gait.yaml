# The README's first run: the paper's initial gait for 20 s (0.30 m/s), A_4 raised to 30 deg at t = 10 s.
name: paper-initial-gait
stop_time: 20.0
step_size: 0.01
components:
  cpg:
    fmu: NACPG                 # a built-in component, or a path to any .fmu
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
            dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}
  fish:
    fmu: RoboticFish
connections:
  - cpg.theta_1 -> fish.theta_cmd_1
  - cpg.theta_2 -> fish.theta_cmd_2
  - cpg.theta_3 -> fish.theta_cmd_3
  - cpg.theta_4 -> fish.theta_cmd_4
events:
  - {at: 10.0, set: {cpg.A_4: 30 deg}}
outputs: [cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4, fish.x, fish.y, fish.vx, fish.vy, fish.u, fish.v]
