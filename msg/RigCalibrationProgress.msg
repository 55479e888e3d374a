# Progress of the extrinsic_calibrator's rig calibration while the board is waved.
Header header
bool collecting
float64 elapsed_s
# Per configured camera: board views so far and the fraction of a 4x4 grid of image cells that a
# view has covered.
string[] cameras
int32[] views
float64[] coverage
# Camera pairs that saw the board at the same instant, as "camA-camB", with the count of such instants.
string[] linked_pairs
int32[] linked_instants
