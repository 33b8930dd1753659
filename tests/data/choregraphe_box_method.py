class MyClass(GeneratedClass):
    def __init__(self):
        GeneratedClass.__init__(self)

    def onInput_onStart(self):
        names = list()
        times = list()
        keys = list()

        names.append("RShoulderPitch")
        times.append([0.8, 1.6])
        keys.append([[0.9, [3, -0.266667, 0], [3, 0.266667, 0]],
                     [1.4, [3, -0.266667, 0], [3, 0, 0]]])

        names.append("RElbowRoll")
        times.append([0.8, 1.6])
        keys.append([[0.6, [3, -0.266667, 0],
                      [3, 0.266667, 0]], [1.01, [3, -0.266667, 0], [3, 0, 0]]])

        try:
            self.motion.angleInterpolationBezier(names, times, keys)
        except BaseException, err:
            self.logger.error(str(err))
        self.onStopped()
