# planning: added by the planning issue
