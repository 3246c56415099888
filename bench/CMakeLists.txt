# bench: KDL peer added by the IK issue
