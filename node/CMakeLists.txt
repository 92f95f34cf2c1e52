# hair-node (devices, OpenNI2 driver plugin, station loop) arrives with the capture network.
