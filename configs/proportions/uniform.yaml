cube: 1
cylinder: 1
cone: 1
sphere: 1
