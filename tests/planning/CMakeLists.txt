# planning tests: added by the planning issue
