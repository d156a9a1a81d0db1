"""Test code that runs inside bpy: functions called in a fresh bpy process through
renders.bpy_process.run_bpy_function("tests.bpy_side.<module>:<function>", ...), returning
JSON-able facts that the test files in tests/ assert on."""
