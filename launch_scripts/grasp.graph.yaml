# The grasping graph (`handgrasp launch grasp object:=SPEC`, `ros2 launch handgrasp
# grasp.launch.py object:=SPEC`): the synthesizer plans a grasp of the object at start-up (and
# any later request on /grasp/request), checking its candidates by a simulated pick-up; the
# controller simulates the plan in pybullet with the contact-force controller and ends the
# graph when the lift and hold are done (exit code 1 if the object was not held), and the
# recorder keeps plan and simulation in a bag.
# Format: launch_scripts/README.md.
name: grasp
arguments:
  object: {default: "cube:0.05", description: "object spec, as for handgrasp synthesize"}
  grip: {default: auto, description: "grip mode or auto"}
  mass: {default: 0.0, description: "kg (0: the object's default)"}
  friction: {default: 0.0, description: "friction coefficient (0: the object's default)"}
  seed: {default: 0, description: the synthesizer's random seed}
  check: {default: pickup, description: "pickup: the first candidate grasp that picks the object up in simulation; none: the first kinematically acceptable"}
  controller: {default: full, description: "full, pd or pd_gravity"}
  realtime_factor: {default: 1.0, description: "simulated seconds per wall second (0: as fast as possible)"}
  output: {default: grasp_recording, description: the bag directory the recorder creates}
nodes:
  - name: grasp_synthesizer
    executable: grasp_synthesizer
    parameters:
      object: $(arg object)
      grip: $(arg grip)
      mass: $(arg mass)
      friction: $(arg friction)
      seed: $(arg seed)
      check: $(arg check)
  - name: grasp_controller
    executable: grasp_controller
    parameters:
      plan: topic
      controller: $(arg controller)
      realtime_factor: $(arg realtime_factor)
      exit_when_done: true
    required: true  # the end of the simulation ends the graph
  - name: bag_recorder
    executable: bag_recorder
    parameters:
      output: $(arg output)
      topics: [/grasp/trajectory, /grasp/object_trajectory, /grasp/result, /sim/hand/joint_states,
               /sim/object/pose, /sim/contacts, /sim/contacts/markers, /sim/result, /tf]
