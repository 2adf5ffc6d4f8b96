"""Sites joined by Zenoh routers (issue #19): the emulated topology, its configs, the test."""
