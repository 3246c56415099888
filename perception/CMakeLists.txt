# perception: nothing to build yet
