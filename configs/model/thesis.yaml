# Table 2.1 of the thesis.
name: thesis
channels: [10, 30, 40]
kernels: [5, 5, 3]
pools: [3, 2]
dense: 180
