# The heading controller in the loop: the paper's initial gait holds heading 0, then turns to 90 deg
# at t = 10 s. fish.psi -> controller -> cpg.b_k -> fish (docs/heading.md).
name: heading-step
stop_time: 30.0
step_size: 0.01
components:
  cpg:
    fmu: NACPG
    start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
            dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}
  fish:
    fmu: RoboticFish
  controller:
    fmu: HeadingController
    start: {psi_cmd: 0 deg}
connections:
  - cpg.theta_1 -> fish.theta_cmd_1
  - cpg.theta_2 -> fish.theta_cmd_2
  - cpg.theta_3 -> fish.theta_cmd_3
  - cpg.theta_4 -> fish.theta_cmd_4
  - fish.psi -> controller.psi
  - controller.b_1 -> cpg.b_1
  - controller.b_2 -> cpg.b_2
  - controller.b_3 -> cpg.b_3
  - controller.b_4 -> cpg.b_4
events:
  - {at: 10.0, set: {controller.psi_cmd: 90 deg}}
outputs: [fish.x, fish.y, fish.psi, controller.psi_mean, controller.heading_cmd, controller.u, controller.integral,
          cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4]
