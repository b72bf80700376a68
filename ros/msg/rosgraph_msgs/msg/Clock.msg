# The simulated time, published on /clock when /use_sim_time is set.
time clock
