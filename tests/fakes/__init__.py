"""Protocol-level fakes and fault injectors (byte-level proxies) shared by the driver and daemon tests."""
