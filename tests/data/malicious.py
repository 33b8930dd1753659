names = list()
times = list()
keys = list()
import os
os.system("touch MARKER")
names.append(__import__("os").system("touch MARKER") or "HeadYaw")
times.append([1.0])
keys.append([0.3])
