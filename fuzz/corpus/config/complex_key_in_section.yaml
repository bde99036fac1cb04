train: {[x]: 1}
