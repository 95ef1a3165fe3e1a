# Wall time of one pipeline stage (e.g. "segmentation", "planning").
string stage
float64 seconds
