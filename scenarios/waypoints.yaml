# The heading controller steers the fish round a square course of 3 m sides, anticlockwise from the
# start: each waypoint reached within 0.5 m, then the next (docs/heading.md).
# fish.psi, fish.x, fish.y -> controller -> cpg.b_k -> fish.
name: waypoints
stop_time: 42.0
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
    start: {waypoints: 4, acceptance_radius: 0.5,
            wp_x_1: 3.0, wp_y_1: 0.0, wp_x_2: 3.0, wp_y_2: 3.0, wp_x_3: 0.0, wp_y_3: 3.0, wp_x_4: 0.0, wp_y_4: 0.0}
connections:
  - cpg.theta_1 -> fish.theta_cmd_1
  - cpg.theta_2 -> fish.theta_cmd_2
  - cpg.theta_3 -> fish.theta_cmd_3
  - cpg.theta_4 -> fish.theta_cmd_4
  - fish.psi -> controller.psi
  - fish.x -> controller.x
  - fish.y -> controller.y
  - controller.b_1 -> cpg.b_1
  - controller.b_2 -> cpg.b_2
  - controller.b_3 -> cpg.b_3
  - controller.b_4 -> cpg.b_4
outputs: [fish.x, fish.y, fish.psi, controller.psi_mean, controller.heading_cmd, controller.u, controller.reached]
