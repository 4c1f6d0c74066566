"""taskframe's sequencer for the ROS 2 export targets (`taskframe/sequence/1`)."""
