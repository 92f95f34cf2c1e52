# Tests that need a real device (a Kinect, a DSLR, a V4L2 camera) and a person. CI leaves them out.
hair_test(usb_hotplug_test SOURCES usb_hotplug_test.cc LINK hair::node_devices LABELS hardware)
hair_test(dslr_hardware_test SOURCES dslr_hardware_test.cc LINK hair::node_devices hair::opencv LABELS hardware FULL_LEAK_STACKS)
