# datasets: nothing to build yet
